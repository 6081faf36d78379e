//! PyO3 bindings of the protodisk engine: conversions at the boundary only.

mod error;

use engine::gravity::{direct_field, tree_field, GravityField};
use engine::particles::PointMasses;
use numpy::{
    IntoPyArray, PyArray1, PyArray2, PyArrayMethods, PyReadonlyArray1, PyReadonlyArray2,
    PyUntypedArrayMethods,
};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;

use error::{to_py_err, InvalidArgumentError};

/// Views an (N, 3) C-contiguous float64 array as N points without copying.
fn as_points<'a>(array: &'a PyReadonlyArray2<'_, f64>, name: &str) -> PyResult<&'a [[f64; 3]]> {
    let shape = array.shape();
    if shape.len() != 2 || shape[1] != 3 {
        return Err(InvalidArgumentError::new_err(format!(
            "{name}: expected shape (N, 3), got {shape:?}"
        )));
    }
    let flat = array
        .as_slice()
        .map_err(|_| InvalidArgumentError::new_err(format!("{name}: must be C-contiguous")))?;
    // SAFETY: [f64; 3] has the size of three f64 and the alignment of one, and
    // `flat` holds exactly 3 N contiguous values that outlive the returned slice.
    Ok(unsafe { std::slice::from_raw_parts(flat.as_ptr().cast::<[f64; 3]>(), shape[0]) })
}

fn as_values<'a>(array: &'a PyReadonlyArray1<'_, f64>, name: &str) -> PyResult<&'a [f64]> {
    array
        .as_slice()
        .map_err(|_| InvalidArgumentError::new_err(format!("{name}: must be C-contiguous")))
}

/// Runs `work` on a pool of `threads` threads, or on rayon's global pool
/// (sized by RAYON_NUM_THREADS or the core count) when `threads` is None.
fn with_threads<T: Send>(threads: Option<usize>, work: impl FnOnce() -> T + Send) -> PyResult<T> {
    match threads {
        None => Ok(work()),
        Some(0) => Err(InvalidArgumentError::new_err("threads: must be at least 1")),
        Some(n) => rayon::ThreadPoolBuilder::new()
            .num_threads(n)
            .build()
            .map(|pool| pool.install(work))
            .map_err(|e| PyValueError::new_err(format!("threads: cannot start {n} threads: {e}"))),
    }
}

/// Accelerations (N, 3) and potentials (N,) as numpy arrays.
type FieldArrays<'py> = (Bound<'py, PyArray2<f64>>, Bound<'py, PyArray1<f64>>);

/// Self-gravity of point masses (code units, G = 1): returns (acc (N, 3), pot (N,)).
#[pyfunction]
#[pyo3(signature = (pos, mass, softening, theta, method, threads=None))]
fn gravity_field<'py>(
    py: Python<'py>,
    pos: PyReadonlyArray2<'py, f64>,
    mass: PyReadonlyArray1<'py, f64>,
    softening: PyReadonlyArray1<'py, f64>,
    theta: f64,
    method: &str,
    threads: Option<usize>,
) -> PyResult<FieldArrays<'py>> {
    let particles = PointMasses::new(
        as_points(&pos, "pos")?,
        as_values(&mass, "mass")?,
        as_values(&softening, "softening")?,
    )
    .map_err(to_py_err)?;
    let field: GravityField = match method {
        "tree" => py
            .detach(|| with_threads(threads, || tree_field(particles, theta)))?
            .map_err(to_py_err)?,
        "direct" => py.detach(|| with_threads(threads, || direct_field(particles)))?,
        other => {
            return Err(InvalidArgumentError::new_err(format!(
                "method: unknown method {other:?} (expected \"tree\" or \"direct\")"
            )))
        }
    };
    let n = field.potential.len();
    let flat: Vec<f64> = field.acceleration.into_iter().flatten().collect();
    let acc = flat.into_pyarray(py).reshape([n, 3])?;
    Ok((acc, field.potential.into_pyarray(py)))
}

/// Number of threads the engine uses when no thread count is given.
#[pyfunction]
fn default_thread_count() -> usize {
    rayon::current_num_threads()
}

#[pymodule]
fn _engine(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("InvalidArgumentError", m.py().get_type::<InvalidArgumentError>())?;
    m.add("MULTIPOLE_ORDER", engine::multipole::ORDER)?;
    m.add("DEFAULT_THETA", engine::gravity::DEFAULT_THETA)?;
    m.add_function(wrap_pyfunction!(gravity_field, m)?)?;
    m.add_function(wrap_pyfunction!(default_thread_count, m)?)?;
    Ok(())
}
