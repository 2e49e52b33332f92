//! The reference as the generic testbed reads it: planned jets, the first set's reverse map
//! along them, jets of the other sets along the reference, the polynomials' window and the
//! default probe times and operating region.

use super::FlatSystem;
use crate::closed_loop::Reference;
use anyhow::{Context, Result, bail};
use flatbed_ftc::analysis::Region;
use flatbed_ftc::{FlatSet, Jet, Polynomial};
use nalgebra::SVector;

/// The default operating region of a system: the box around the reference's states and inputs
/// from just before to just after its probe times, widened by 10 % of each range (at least 1e-3
/// in the quantity's unit), with input derivatives bounded by twice the reference's largest
/// input rate (at least 1e-3).
pub fn region_around_reference<
    S,
    const NX: usize,
    const NU: usize,
    const K: usize,
    const N: usize,
    const NI: usize,
>(
    sys: &S,
    cfg: &S::Config,
) -> Result<Region<NX, NU>>
where
    S: FlatSystem<NX, NU, K, N, NI> + ?Sized,
{
    let times = sys.probe_times(cfg);
    let (t0, t1) = times
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &t| {
            (a.min(t), b.max(t))
        });
    if !(t0.is_finite() && t1.is_finite()) {
        bail!("system `{}` gives no probe times", sys.id());
    }
    let reference = reference_fn(sys.flat_sets(cfg), sys.reference_jets(cfg)?);
    let n = 200;
    let step = (t1 - t0) / f64::from(n);
    let mut x_min = [f64::INFINITY; NX];
    let mut x_max = [f64::NEG_INFINITY; NX];
    let mut u_min = [f64::INFINITY; NU];
    let mut u_max = [f64::NEG_INFINITY; NU];
    let mut rate = [0.0f64; NU];
    let mut last: Option<SVector<f64, NU>> = None;
    for i in 0..=n {
        let t = t0 + step * f64::from(i);
        let p = reference(t).with_context(|| format!("reference infeasible at t = {t} s"))?;
        for k in 0..NX {
            x_min[k] = x_min[k].min(p.x[k]);
            x_max[k] = x_max[k].max(p.x[k]);
        }
        for l in 0..NU {
            u_min[l] = u_min[l].min(p.u[l]);
            u_max[l] = u_max[l].max(p.u[l]);
            if let Some(prev) = last
                && step > 0.0
            {
                rate[l] = rate[l].max(((p.u[l] - prev[l]) / step).abs());
            }
        }
        last = Some(p.u);
    }
    let widen = |lo: &mut f64, hi: &mut f64| {
        let m = (0.1 * (*hi - *lo)).max(1e-3);
        *lo -= m;
        *hi += m;
    };
    for k in 0..NX {
        widen(&mut x_min[k], &mut x_max[k]);
    }
    for l in 0..NU {
        widen(&mut u_min[l], &mut u_max[l]);
    }
    Ok(Region {
        x_min,
        x_max,
        u_min,
        u_max,
        u_rate_max: rate.map(|r| (2.0 * r).max(1e-3)),
    })
}

/// Planned jets of a set's outputs as a function of time t (s): column c holds the c-th time
/// derivative.
pub type PlannedJets<const NU: usize, const K: usize> =
    Box<dyn Fn(f64) -> Jet<NU, K> + Send + Sync>;

/// The jet of the outputs planned by `polys` at time `t` (s): column c holds the c-th derivative.
pub fn polynomial_jet<const NU: usize, const K: usize>(
    polys: &[Polynomial; NU],
    t: f64,
) -> Jet<NU, K> {
    Jet::<NU, K>::from_fn(|r, c| polys[r].eval(t, c))
}

/// The reference as a function of time: the first set's reverse map along the planned jets.
pub fn reference_fn<const NX: usize, const NU: usize, const K: usize>(
    sets: Vec<Box<dyn FlatSet<NX, NU, K>>>,
    planned: PlannedJets<NU, K>,
) -> Reference<NX, NU> {
    let mut sets = sets;
    let first = sets.swap_remove(0);
    Box::new(move |t| first.reverse(&planned(t)))
}

/// Jets of `set`'s outputs along the reference at `times`: value h(x_ref(t)) and time
/// derivatives up to order K − 1 (at most 4) by central differences with step `h` (s).
pub fn jets_along_reference<const NX: usize, const NU: usize, const K: usize>(
    set: &dyn FlatSet<NX, NU, K>,
    reference: &Reference<NX, NU>,
    times: &[f64],
    h: f64,
) -> Result<Vec<Jet<NU, K>>> {
    if K > 5 {
        bail!(
            "jets along the reference need derivatives up to order 4, asked for {}",
            K - 1
        );
    }
    let z = |t: f64| -> Result<SVector<f64, NU>> {
        let p = reference(t).with_context(|| format!("reference infeasible at t = {t} s"))?;
        Ok(set.output(&p.x))
    };
    times
        .iter()
        .map(|&t| {
            let s: Vec<SVector<f64, NU>> = (-2..=2)
                .map(|i| z(t + f64::from(i) * h))
                .collect::<Result<_>>()?;
            let d = [
                s[2],
                (s[3] - s[1]) / (2.0 * h),
                (s[3] - s[2] * 2.0 + s[1]) / (h * h),
                (s[4] - s[3] * 2.0 + s[1] * 2.0 - s[0]) / (2.0 * h.powi(3)),
                (s[4] - s[3] * 4.0 + s[2] * 6.0 - s[1] * 4.0 + s[0]) / h.powi(4),
            ];
            Ok(Jet::<NU, K>::from_fn(|r, c| d[c][r]))
        })
        .collect()
}

/// The window (start, end), s, that reference polynomials plan over: the earliest start and the
/// latest end of their manoeuvres.
pub fn polynomial_window(polys: &[Polynomial]) -> (f64, f64) {
    polys
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), p| {
            (a.min(p.t0_s), b.max(p.t0_s + p.duration_s))
        })
}

/// The default probe times (s) over a window (start, end): 11 times from 5 % to 95 % of it.
pub fn probe_times_over((t0, t1): (f64, f64)) -> Vec<f64> {
    (0..=10)
        .map(|i| t0 + (t1 - t0) * (0.05 + 0.09 * f64::from(i)))
        .collect()
}
