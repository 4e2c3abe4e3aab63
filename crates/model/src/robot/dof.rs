//! Fixed-capacity vectors and matrices over a robot's generalized coordinates (no heap).

use super::description::MAX_DOF;
use nalgebra::DMatrix;

/// A vector of `len <= MAX_DOF` generalized coordinates, velocities, accelerations or forces,
/// in the order `[x, y, z, phi, theta, psi, q_1 ... q_n]`, stored inline (no heap). It
/// dereferences to the slice `&[f64]` of its `len` entries.
#[derive(Clone, Copy, PartialEq)]
pub struct DofVector {
    len: usize,
    data: [f64; MAX_DOF],
}

impl DofVector {
    /// `len` zeros.
    ///
    /// # Panics
    /// If `len > MAX_DOF`.
    #[inline]
    pub fn zeros(len: usize) -> DofVector {
        assert!(len <= MAX_DOF, "{len} coordinates, at most {MAX_DOF}");
        DofVector {
            len,
            data: [0.0; MAX_DOF],
        }
    }

    /// A copy of `v`.
    ///
    /// # Panics
    /// If `v.len() > MAX_DOF`.
    #[inline]
    pub fn from_slice(v: &[f64]) -> DofVector {
        let mut out = DofVector::zeros(v.len());
        out.data[..v.len()].copy_from_slice(v);
        out
    }

    /// The entries.
    #[inline]
    pub fn as_slice(&self) -> &[f64] {
        &self.data[..self.len]
    }

    /// The entries, mutable.
    #[inline]
    pub fn as_mut_slice(&mut self) -> &mut [f64] {
        &mut self.data[..self.len]
    }
}

impl std::ops::Deref for DofVector {
    type Target = [f64];
    #[inline]
    fn deref(&self) -> &[f64] {
        self.as_slice()
    }
}

impl std::ops::DerefMut for DofVector {
    #[inline]
    fn deref_mut(&mut self) -> &mut [f64] {
        self.as_mut_slice()
    }
}

impl std::fmt::Debug for DofVector {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        self.as_slice().fmt(f)
    }
}

/// A `rows x cols` matrix (`rows, cols <= MAX_DOF`) stored inline, row by row (no heap):
/// the mass matrix, Jacobians, input maps. Entries are read and written as `m[(i, j)]`.
#[derive(Clone, Copy, PartialEq)]
pub struct DofMatrix {
    rows: usize,
    cols: usize,
    data: [[f64; MAX_DOF]; MAX_DOF],
}

impl DofMatrix {
    /// Zeros.
    ///
    /// # Panics
    /// If `rows` or `cols` exceeds `MAX_DOF`.
    #[inline]
    pub fn zeros(rows: usize, cols: usize) -> DofMatrix {
        assert!(rows <= MAX_DOF && cols <= MAX_DOF, "{rows} x {cols}");
        DofMatrix {
            rows,
            cols,
            data: [[0.0; MAX_DOF]; MAX_DOF],
        }
    }

    /// Number of rows.
    #[inline]
    pub fn nrows(&self) -> usize {
        self.rows
    }

    /// Number of columns.
    #[inline]
    pub fn ncols(&self) -> usize {
        self.cols
    }

    /// Row `i` (its `cols` entries).
    #[inline]
    pub fn row(&self, i: usize) -> &[f64] {
        &self.data[i][..self.cols]
    }

    /// `self * v` (`v` of length `cols`).
    ///
    /// # Panics
    /// If `v.len() != cols`.
    pub fn mul_vec(&self, v: &[f64]) -> DofVector {
        assert_eq!(v.len(), self.cols, "vector length");
        let mut out = DofVector::zeros(self.rows);
        for i in 0..self.rows {
            out[i] = self.row(i).iter().zip(v).map(|(a, b)| a * b).sum();
        }
        out
    }

    /// A heap copy as an nalgebra matrix (not for the hot path).
    pub fn to_dmatrix(&self) -> DMatrix<f64> {
        DMatrix::from_fn(self.rows, self.cols, |i, j| self.data[i][j])
    }
}

impl std::ops::Index<(usize, usize)> for DofMatrix {
    type Output = f64;
    #[inline]
    fn index(&self, (i, j): (usize, usize)) -> &f64 {
        assert!(i < self.rows && j < self.cols, "({i}, {j}) out of range");
        &self.data[i][j]
    }
}

impl std::ops::IndexMut<(usize, usize)> for DofMatrix {
    #[inline]
    fn index_mut(&mut self, (i, j): (usize, usize)) -> &mut f64 {
        assert!(i < self.rows && j < self.cols, "({i}, {j}) out of range");
        &mut self.data[i][j]
    }
}

impl std::fmt::Debug for DofMatrix {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_list()
            .entries((0..self.rows).map(|i| self.row(i)))
            .finish()
    }
}
