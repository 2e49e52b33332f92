//! Jets of flat outputs: values and time derivatives, stored column by derivative order.

use nalgebra::SMatrix;

/// A jet of `NZ` flat outputs with `K` entries each: column `j` holds the `j`-th time derivative
/// (column 0 the values). Units are those of the outputs per second^j.
pub type Jet<const NZ: usize, const K: usize> = SMatrix<f64, NZ, K>;

/// Builds a jet from rows, one row per flat output: `[z, ż, z̈, …]`.
pub fn jet_from_rows<const NZ: usize, const K: usize>(rows: [[f64; K]; NZ]) -> Jet<NZ, K> {
    Jet::<NZ, K>::from_fn(|i, j| rows[i][j])
}
