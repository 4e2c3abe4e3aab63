//! numpy arrays in and out: one row of `width` numbers, `(width,)`, or a batch, `(N, width)`.
//!
//! **Choice:** every argument of a batched call is one row or a batch; the batches must have
//! the same `N`, and a single row is used for every row of the batch (broadcast), so that,
//! for instance, one input vector can be applied at many states.

use crate::errors::value_error;
use numpy::ndarray::{ArrayD, IxDyn};
use numpy::{AllowTypeChange, IntoPyArray, PyArrayLikeDyn, PyUntypedArrayMethods};
use pyo3::prelude::*;
use rayon::prelude::*;

/// Rows of numbers read from a Python argument (copied: the computation runs without the GIL).
pub struct Rows {
    data: Vec<f64>,
    width: usize,
    /// `None` for one row `(width,)`, `Some(N)` for a batch `(N, width)`.
    pub batch: Option<usize>,
}

impl Rows {
    /// Reads `obj` (any array-like of numbers) as rows of `width`; `name` is the argument's
    /// name in the error.
    pub fn read(name: &str, obj: &Bound<'_, PyAny>, width: usize) -> PyResult<Rows> {
        let arr: PyArrayLikeDyn<'_, f64, AllowTypeChange> = obj.extract().map_err(|e| {
            value_error(format!(
                "{name} must be an array of numbers of shape ({width},) or (N, {width}): {e}"
            ))
        })?;
        let shape = arr.shape().to_vec();
        let batch = match shape.as_slice() {
            [w] if *w == width => None,
            [n, w] if *w == width => Some(*n),
            _ => {
                return Err(value_error(format!(
                    "{name} must have shape ({width},) or (N, {width}), not {}",
                    fmt_shape(&shape)
                )))
            }
        };
        let data: Vec<f64> = match arr.as_slice() {
            Ok(s) => s.to_vec(),
            // Not contiguous: element by element, in logical (row-major) order.
            Err(_) => arr.as_array().iter().copied().collect(),
        };
        Ok(Rows { data, width, batch })
    }

    /// A row of zeros (an argument left out).
    pub fn zeros(width: usize) -> Rows {
        Rows {
            data: vec![0.0; width],
            width,
            batch: None,
        }
    }

    /// Row `k` (the single row whatever `k`, for one row).
    #[inline]
    pub fn row(&self, k: usize) -> &[f64] {
        match self.batch {
            None => &self.data[..self.width],
            Some(_) => &self.data[k * self.width..(k + 1) * self.width],
        }
    }

    /// Row `k` as an array of 8 (for `width` 8).
    #[inline]
    pub fn row8(&self, k: usize) -> [f64; 8] {
        let mut a = [0.0; 8];
        a.copy_from_slice(self.row(k));
        a
    }
}

/// `(8,)`-style text of a shape.
pub fn fmt_shape(shape: &[usize]) -> String {
    match shape {
        [n] => format!("({n},)"),
        s => format!(
            "({})",
            s.iter()
                .map(|d| d.to_string())
                .collect::<Vec<_>>()
                .join(", ")
        ),
    }
}

/// The common batch of the arguments (`None` if every one is a single row).
pub fn common_batch(args: &[(&str, &Rows)]) -> PyResult<Option<usize>> {
    let mut found: Option<(&str, usize)> = None;
    for (name, r) in args {
        if let Some(n) = r.batch {
            match found {
                Some((other, m)) if m != n => {
                    return Err(value_error(format!(
                        "{other} has {m} rows but {name} has {n}: batches must have the same \
                         number of rows (or be one row, used for every row)"
                    )))
                }
                Some(_) => {}
                None => found = Some((name, n)),
            }
        }
    }
    Ok(found.map(|(_, n)| n))
}

/// Rows per parallel task; below two of them a batch is computed on the calling thread.
const CHUNK: usize = 512;

/// `count` output rows of `width` numbers, row `k` written by `f(k, row)`: in parallel on
/// rayon's pool for large batches. Call it without the GIL.
pub fn map_rows<F>(count: usize, width: usize, f: F) -> Vec<f64>
where
    F: Fn(usize, &mut [f64]) + Sync,
{
    let mut out = vec![0.0; count * width];
    if width == 0 {
        return out;
    }
    if count < 2 * CHUNK {
        for (k, row) in out.chunks_mut(width).enumerate() {
            f(k, row);
        }
    } else {
        out.par_chunks_mut(width * CHUNK)
            .enumerate()
            .for_each(|(c, chunk)| {
                for (j, row) in chunk.chunks_mut(width).enumerate() {
                    f(c * CHUNK + j, row);
                }
            });
    }
    out
}

/// The numpy array of `data`: shape `shape` for one row, `(N, *shape)` for a batch of `N`; a
/// Python float for one row of shape `()`.
pub fn to_python<'py>(
    py: Python<'py>,
    batch: Option<usize>,
    shape: &[usize],
    data: Vec<f64>,
) -> PyResult<Bound<'py, PyAny>> {
    if batch.is_none() && shape.is_empty() {
        return Ok(pyo3::types::PyFloat::new(py, data[0]).into_any());
    }
    let mut full: Vec<usize> = batch.into_iter().collect();
    full.extend_from_slice(shape);
    let arr = ArrayD::from_shape_vec(IxDyn(&full), data)
        .map_err(|e| value_error(format!("internal shape error: {e}")))?;
    Ok(arr.into_pyarray(py).into_any())
}
