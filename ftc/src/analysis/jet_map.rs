//! The jet map F: w ↦ Z of a model and candidate outputs, and its Jacobian, by nested dual
//! numbers.
//!
//! ```text
//! w = (x, u, u̇, …, u⁽ʳ⁻¹⁾)           NX + NU·r unknowns
//! Z = (z, ż, …, z⁽ʳ⁾)                 NZ·(r + 1) jet entries,  z⁽ᵏ⁾ = L_Fᵏ h
//! F(w) = (f(x, u), u̇, …, u⁽ʳ⁻¹⁾, 0)   the prolonged vector field
//! ```
//! z⁽ᵏ⁾ reads u up to u⁽ᵏ⁻¹⁾, so the last block of the prolonged field (u⁽ʳ⁾) is never multiplied
//! by a non-zero partial derivative and is set to zero.
//!
//! Each Lie derivative is one directional derivative: L_F g(w) = d/dε g(w + ε·F(w)) at ε = 0,
//! i.e. g evaluated with `Dual<T>` arguments `w + ε·F(w)`. Order r nests r dual numbers, and the
//! Jacobian of Z adds one more (`Dual64` innermost, one pass per unknown). This is exact (no
//! truncation, no finite differences) and costs about 3ʳ scalar operations per operation of f —
//! cheap for r ≤ 6, the highest order supported.

use crate::analysis::outputs::Outputs;
use crate::error::AnalysisError;
use crate::flat::{Model, Scalar};
use num_dual::{Dual, Dual64};
use std::marker::PhantomData;

/// Highest jet order r (highest output derivative z⁽ʳ⁾) the jet map supports.
pub const MAX_ORDER: usize = 6;

/// A prolonged system: unknowns w, the prolonged field F(w) and the outputs z(w), generic over
/// the scalar.
pub(crate) trait Prolonged {
    /// Number of outputs NZ.
    fn outputs_len(&self) -> usize;
    /// F(w) into `out` (same length as `w`).
    fn field<T: Scalar>(&self, w: &[T], out: &mut [T]);
    /// z = h(x) into `out[..NZ]`.
    fn outputs<T: Scalar>(&self, w: &[T], out: &mut [T]);
}

/// The jet map of `model` and `outputs` at order r (1 ≤ r ≤ [`MAX_ORDER`]).
pub(crate) struct JetMap<'a, M, H, const NX: usize, const NU: usize, const NZ: usize> {
    model: &'a M,
    outputs: &'a H,
    order: usize,
}

impl<'a, M, H, const NX: usize, const NU: usize, const NZ: usize> JetMap<'a, M, H, NX, NU, NZ>
where
    M: Model<NX, NU>,
    H: Outputs<NX, NZ>,
{
    /// The jet map at order `order`; its unknowns and jet entries must fit `capacity`.
    pub(crate) fn new(
        model: &'a M,
        outputs: &'a H,
        order: usize,
        capacity: usize,
    ) -> Result<Self, AnalysisError> {
        if order == 0 || order > MAX_ORDER {
            return Err(AnalysisError::Order {
                order,
                max: MAX_ORDER,
            });
        }
        let map = Self {
            model,
            outputs,
            order,
        };
        let size = map.unknowns().max(map.entries());
        if size > capacity {
            return Err(AnalysisError::TooLarge {
                what: "jet map (unknowns or jet entries)",
                size,
                max: capacity,
            });
        }
        Ok(map)
    }

    /// The jet map at an order and buffer capacity the caller has already validated (as
    /// [`new`](Self::new) would): 1 ≤ `order` ≤ [`MAX_ORDER`], unknowns and entries ≤ the `C`
    /// used in [`eval`](Self::eval) and [`jacobian`](Self::jacobian).
    pub(crate) fn validated(model: &'a M, outputs: &'a H, order: usize) -> Self {
        Self {
            model,
            outputs,
            order,
        }
    }

    /// Number of unknowns NX + NU·r.
    pub(crate) fn unknowns(&self) -> usize {
        NX + NU * self.order
    }

    /// Number of jet entries NZ·(r + 1).
    pub(crate) fn entries(&self) -> usize {
        NZ * (self.order + 1)
    }

    /// Z = F(w) into `out` (length [`entries`](Self::entries)), order-major:
    /// `out[k·NZ + j]` = z_j⁽ᵏ⁾.
    pub(crate) fn eval<T: Scalar, const C: usize>(&self, w: &[T], out: &mut [T]) {
        // Invariant: 1 ≤ order ≤ MAX_ORDER (checked in `new`).
        match self.order {
            1 => <Next<Zeroth>>::eval::<_, T, C>(self, w, out),
            2 => <Next<Next<Zeroth>>>::eval::<_, T, C>(self, w, out),
            3 => <Next<Next<Next<Zeroth>>>>::eval::<_, T, C>(self, w, out),
            4 => <Next<Next<Next<Next<Zeroth>>>>>::eval::<_, T, C>(self, w, out),
            5 => <Next<Next<Next<Next<Next<Zeroth>>>>>>::eval::<_, T, C>(self, w, out),
            _ => <Next<Next<Next<Next<Next<Next<Zeroth>>>>>>>::eval::<_, T, C>(self, w, out),
        }
    }

    /// The values Z = F(w) and the Jacobian ∂Z/∂w at `w`: `values` gets Z, and `put(row, col,
    /// ∂Z_row/∂w_col)` is called for every entry. One forward pass per unknown.
    pub(crate) fn jacobian<const C: usize>(
        &self,
        w: &[f64],
        values: &mut [f64],
        mut put: impl FnMut(usize, usize, f64),
    ) {
        let n = w.len();
        let ne = values.len();
        let mut wd = [Dual64::new(0.0, 0.0); C];
        for (d, &v) in wd.iter_mut().zip(w) {
            d.re = v;
        }
        let mut out = [Dual64::new(0.0, 0.0); C];
        for col in 0..n {
            wd[col].eps = 1.0;
            self.eval::<Dual64, C>(&wd[..n], &mut out[..ne]);
            wd[col].eps = 0.0;
            for (row, o) in out[..ne].iter().enumerate() {
                put(row, col, o.eps);
            }
            if col == 0 {
                for (v, o) in values.iter_mut().zip(&out[..ne]) {
                    *v = o.re;
                }
            }
        }
    }
}

impl<M, H, const NX: usize, const NU: usize, const NZ: usize> Prolonged
    for JetMap<'_, M, H, NX, NU, NZ>
where
    M: Model<NX, NU>,
    H: Outputs<NX, NZ>,
{
    fn outputs_len(&self) -> usize {
        NZ
    }

    fn field<T: Scalar>(&self, w: &[T], out: &mut [T]) {
        let n = w.len();
        let x: [T; NX] = std::array::from_fn(|i| w[i]);
        let u: [T; NU] = std::array::from_fn(|j| w[NX + j]);
        out[..NX].copy_from_slice(&self.model.f(&x, &u));
        // d/dt u⁽ᵏ⁾ = u⁽ᵏ⁺¹⁾; the last block (u⁽ʳ⁾) is never needed.
        out[NX..n - NU].copy_from_slice(&w[NX + NU..n]);
        for o in &mut out[n - NU..n] {
            *o = T::from(0.0);
        }
    }

    fn outputs<T: Scalar>(&self, w: &[T], out: &mut [T]) {
        let x: [T; NX] = std::array::from_fn(|i| w[i]);
        out[..NZ].copy_from_slice(&self.outputs.h(&x));
    }
}

/// One level of the Lie-derivative tower: the jet entries of orders 0..=ORDER.
trait Level {
    const ORDER: usize;
    /// Entries of orders 0..=ORDER at `w` into `out[..(ORDER + 1)·NZ]`, with stack buffers of
    /// `C` scalars.
    fn eval<P: Prolonged, T: Scalar, const C: usize>(p: &P, w: &[T], out: &mut [T]);
}

/// Order 0: z = h(x).
struct Zeroth;

/// Order L::ORDER + 1, from L evaluated at w + ε·F(w).
struct Next<L>(PhantomData<L>);

impl Level for Zeroth {
    const ORDER: usize = 0;
    fn eval<P: Prolonged, T: Scalar, const C: usize>(p: &P, w: &[T], out: &mut [T]) {
        p.outputs(w, out);
    }
}

impl<L: Level> Level for Next<L> {
    const ORDER: usize = L::ORDER + 1;
    fn eval<P: Prolonged, T: Scalar, const C: usize>(p: &P, w: &[T], out: &mut [T]) {
        let n = w.len();
        let nz = p.outputs_len();
        let zero = T::from(0.0);
        let mut field = [zero; C];
        p.field(w, &mut field[..n]);
        let lifted: [Dual<T>; C] = std::array::from_fn(|i| {
            if i < n {
                Dual::new(w[i], field[i])
            } else {
                Dual::new(zero, zero)
            }
        });
        let below = Self::ORDER * nz;
        let mut inner = [Dual::new(zero, zero); C];
        L::eval::<P, Dual<T>, C>(p, &lifted[..n], &mut inner[..below]);
        for (o, i) in out[..below].iter_mut().zip(&inner[..below]) {
            *o = i.re;
        }
        for j in 0..nz {
            out[below + j] = inner[below - nz + j].eps;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::analysis::outputs::StateSubset;

    /// A double integrator with a cubic drag: ẋ = v, v̇ = u − c·v³.
    struct Drag;
    impl Model<2, 1> for Drag {
        fn state_names(&self) -> [&'static str; 2] {
            ["x", "v"]
        }
        fn input_names(&self) -> [&'static str; 1] {
            ["u"]
        }
        fn state_units(&self) -> [&'static str; 2] {
            ["m", "m/s"]
        }
        fn input_units(&self) -> [&'static str; 1] {
            ["m/s^2"]
        }
        fn f<T: Scalar>(&self, x: &[T; 2], u: &[T; 1]) -> [T; 2] {
            [x[1], u[0] - x[1].powi(3) * 0.3]
        }
    }

    #[test]
    fn jets_are_the_analytic_time_derivatives() {
        // z = x: ż = v, z̈ = u − c·v³, z⃛ = u̇ − 3c·v²·(u − c·v³).
        let h = StateSubset::<2, 1>::new([0]).expect("valid");
        let map = JetMap::new(&Drag, &h, 3, 16).expect("order 3");
        let (x, v, u, du, ddu) = (0.4, -1.3, 0.7, 2.1, -0.6);
        let mut z = [0.0; 4];
        map.eval::<f64, 16>(&[x, v, u, du, ddu], &mut z);
        let c = 0.3;
        let acc = u - c * v * v * v;
        let expected = [x, v, acc, du - 3.0 * c * v * v * acc];
        for (k, (a, e)) in z.iter().zip(expected).enumerate() {
            assert!((a - e).abs() < 1e-14, "order {k}: {a} vs {e}");
        }
    }

    #[test]
    fn jacobian_matches_central_differences() {
        let h = StateSubset::<2, 1>::new([0]).expect("valid");
        let map = JetMap::new(&Drag, &h, 3, 16).expect("order 3");
        let w = [0.4, -1.3, 0.7, 2.1, -0.6];
        let mut values = [0.0; 4];
        let mut jac = [[0.0; 5]; 4];
        map.jacobian::<16>(&w, &mut values, |r, c, d| jac[r][c] = d);
        for col in 0..5 {
            let step = 1e-6;
            let (mut wp, mut wm) = (w, w);
            wp[col] += step;
            wm[col] -= step;
            let (mut zp, mut zm) = ([0.0; 4], [0.0; 4]);
            map.eval::<f64, 16>(&wp, &mut zp);
            map.eval::<f64, 16>(&wm, &mut zm);
            for row in 0..4 {
                let fd = (zp[row] - zm[row]) / (2.0 * step);
                assert!(
                    (fd - jac[row][col]).abs() < 1e-7,
                    "{row},{col}: {fd} vs {}",
                    jac[row][col]
                );
            }
        }
    }

    /// A planar thrust-vectoring body (PVTOL): m ẍ = F₁c − F₂s, m ÿ = F₁s + F₂c − m g,
    /// J θ̈ = r F₁ (m = 1.5, J = 0.05, r = 0.25, g = 9.81).
    struct Fan;
    impl Model<6, 2> for Fan {
        fn state_names(&self) -> [&'static str; 6] {
            ["x", "y", "th", "vx", "vy", "w"]
        }
        fn input_names(&self) -> [&'static str; 2] {
            ["f1", "f2"]
        }
        fn state_units(&self) -> [&'static str; 6] {
            ["m", "m", "rad", "m/s", "m/s", "rad/s"]
        }
        fn input_units(&self) -> [&'static str; 2] {
            ["N", "N"]
        }
        fn f<T: Scalar>(&self, x: &[T; 6], u: &[T; 2]) -> [T; 6] {
            let (s, c) = (x[2].sin(), x[2].cos());
            [
                x[3],
                x[4],
                x[5],
                (u[0] * c - u[1] * s) / 1.5,
                (u[0] * s + u[1] * c) / 1.5 - 9.81,
                u[0] * 5.0,
            ]
        }
    }

    /// z = (x − ε s, y + ε c), ε = J/(m r).
    struct FanZ;
    impl Outputs<6, 2> for FanZ {
        fn label(&self, _: &[&'static str; 6]) -> String {
            "z".into()
        }
        fn h<T: Scalar>(&self, x: &[T; 6]) -> [T; 2] {
            let e = 0.05 / (1.5 * 0.25);
            [x[0] - x[2].sin() * e, x[1] + x[2].cos() * e]
        }
    }

    #[test]
    fn two_input_jets_up_to_the_snap_match_the_analytic_ones() {
        // (z̈₁, z̈₂ + g) = A·e₁, z⃛ = Ȧ·e₁ − A·θ̇·e₂, z⁽⁴⁾ = (Ä − A·θ̇²)·e₁ − (2·Ȧ·θ̇ + A·θ̈)·e₂
        // with e₁ = (−s, c), e₂ = (c, s), A = F₂/m − ε·θ̇².
        let map = JetMap::new(&Fan, &FanZ, 4, 32).expect("order 4");
        let (th, om) = (0.3, -0.7);
        let (f1, f2, df1, df2, ddf1, ddf2) = (1.2, 14.0, 0.4, -0.9, 0.3, 0.8);
        let w = [
            0.1, 0.2, th, 0.5, -0.4, om, f1, f2, df1, df2, ddf1, ddf2, 0.0, 0.0,
        ];
        let mut z = [0.0; 10];
        map.eval::<f64, 32>(&w, &mut z);
        let (m, eps) = (1.5, 0.05 / (1.5 * 0.25));
        let (thdd, thddd) = (5.0 * f1, 5.0 * df1);
        let a = f2 / m - eps * om * om;
        let ad = df2 / m - 2.0 * eps * om * thdd;
        let add = ddf2 / m - 2.0 * eps * (thdd * thdd + om * thddd);
        let (e1, e2) = ([-th.sin(), th.cos()], [th.cos(), th.sin()]);
        for i in 0..2 {
            let g = if i == 1 { 9.81 } else { 0.0 };
            let expected = [
                a * e1[i] - g,
                ad * e1[i] - a * om * e2[i],
                (add - a * om * om) * e1[i] - (2.0 * ad * om + a * thdd) * e2[i],
            ];
            for (k, e) in expected.iter().enumerate() {
                let got = z[(k + 2) * 2 + i];
                assert!(
                    (got - e).abs() < 1e-12,
                    "z{} order {}: {got} vs {e}",
                    i + 1,
                    k + 2
                );
            }
        }
    }

    #[test]
    fn orders_outside_the_supported_range_are_errors() {
        let h = StateSubset::<2, 1>::new([0]).expect("valid");
        assert!(JetMap::new(&Drag, &h, 0, 16).is_err());
        assert!(JetMap::new(&Drag, &h, MAX_ORDER + 1, 64).is_err());
        assert!(JetMap::new(&Drag, &h, 6, 4).is_err());
    }
}
