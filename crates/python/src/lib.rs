//! PyO3 bindings of the protodisk engine: conversions at the boundary only.

mod error;
mod parameters;
mod simulation;

use engine::eos::{Cooling, Eos};
use engine::gravity::{direct_field, tree_field, GravityField};
use engine::particles::PointMasses;
use engine::sph::{hydro, Gas, SphParams};
use numpy::{
    IntoPyArray, PyArray1, PyArray2, PyArrayMethods, PyReadonlyArray1, PyReadonlyArray2,
    PyUntypedArrayMethods,
};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::PyDict;
use std::collections::BTreeMap;
use std::sync::{Arc, Mutex};

use error::{to_py_err, InvalidArgumentError, NumericalError};

/// The engine allocates many short-lived buffers per sub-step (neighbour
/// lists, tree-walk lists) from several threads at once: mimalloc's
/// per-thread heaps serve those faster than the system allocator.
#[global_allocator]
static ALLOCATOR: mimalloc::MiMalloc = mimalloc::MiMalloc;

/// `mi_option_purge_delay`: its place in mimalloc.h's `mi_option_e` (the
/// same in mimalloc 2 and 3; the Rust bindings name no constant for it).
const MI_OPTION_PURGE_DELAY: libmimalloc_sys::mi_option_t = 15;

/// Keeps the memory freed between sub-steps for the next ones instead of
/// handing it back to the system after 10 ms: a sub-step reuses nearly the
/// same buffers, and every page returned is zeroed by the kernel when touched
/// again (8 % of a base step of the 1e5 disk).
fn keep_freed_memory() {
    // SAFETY: setting an option is thread-safe and takes any value; -1 is
    // mimalloc's "never purge".
    unsafe { libmimalloc_sys::mi_option_set(MI_OPTION_PURGE_DELAY, -1) };
}

/// Views an (N, 3) C-contiguous float64 array as N vectors without copying.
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
/// Pools are kept for the next call: starting threads for every call costs
/// more than many calls' work (fresh threads also fault in fresh memory).
fn with_threads<T: Send>(threads: Option<usize>, work: impl FnOnce() -> T + Send) -> PyResult<T> {
    static POOLS: Mutex<BTreeMap<usize, Arc<rayon::ThreadPool>>> = Mutex::new(BTreeMap::new());
    let n = match threads {
        None => return Ok(work()),
        Some(0) => return Err(InvalidArgumentError::new_err("threads: must be at least 1")),
        Some(n) => n,
    };
    let pool = {
        let mut pools = POOLS.lock().unwrap_or_else(|poisoned| poisoned.into_inner());
        match pools.get(&n) {
            Some(pool) => Arc::clone(pool),
            None => {
                let pool = rayon::ThreadPoolBuilder::new().num_threads(n).build().map_err(|e| {
                    PyValueError::new_err(format!("threads: cannot start {n} threads: {e}"))
                })?;
                Arc::clone(pools.entry(n).or_insert(Arc::new(pool)))
            }
        }
    };
    Ok(pool.install(work))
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

/// Builds an equation of state from its name and parameters.
#[allow(clippy::too_many_arguments)]
fn equation_of_state(
    name: &str,
    profile_radius: Option<Vec<f64>>,
    profile_temperature: Option<Vec<f64>>,
    centre: [f64; 3],
    gamma: f64,
    temperature_max: Option<f64>,
) -> PyResult<Eos> {
    Ok(match name {
        "isothermal-profile" => Eos::IsothermalProfile {
            radius: profile_radius.ok_or_else(|| {
                InvalidArgumentError::new_err("profile_radius: required by isothermal-profile")
            })?,
            temperature: profile_temperature.ok_or_else(|| {
                InvalidArgumentError::new_err("profile_temperature: required by isothermal-profile")
            })?,
            centre,
        },
        "isothermal-fixed" => Eos::IsothermalFixed,
        "adiabatic" => Eos::Adiabatic { gamma },
        "adiabatic-capped" => Eos::AdiabaticCapped {
            gamma,
            temperature_max: temperature_max.ok_or_else(|| {
                InvalidArgumentError::new_err("temperature_max: required by adiabatic-capped")
            })?,
        },
        other => {
            return Err(InvalidArgumentError::new_err(format!(
                "eos: unknown equation of state {other:?} (expected isothermal-profile, \
                 isothermal-fixed, adiabatic or adiabatic-capped)"
            )))
        }
    })
}

/// Smoothing lengths, densities, thermal state and hydro forces of gas particles.
#[pyfunction]
#[pyo3(signature = (pos, vel, mass, thermal, h, eos, profile_radius, profile_temperature, centre,
    gamma, temperature_max, kelvin_per_c2, n_neighbours, alpha, beta, viscosity_eta, balsara, two_d,
    threads=None))]
#[allow(clippy::too_many_arguments)]
fn sph_hydro<'py>(
    py: Python<'py>,
    pos: PyReadonlyArray2<'py, f64>,
    vel: PyReadonlyArray2<'py, f64>,
    mass: PyReadonlyArray1<'py, f64>,
    thermal: PyReadonlyArray1<'py, f64>,
    h: Option<PyReadonlyArray1<'py, f64>>,
    eos: &str,
    profile_radius: Option<Vec<f64>>,
    profile_temperature: Option<Vec<f64>>,
    centre: [f64; 3],
    gamma: f64,
    temperature_max: Option<f64>,
    kelvin_per_c2: f64,
    n_neighbours: usize,
    alpha: f64,
    beta: f64,
    viscosity_eta: f64,
    balsara: bool,
    two_d: bool,
    threads: Option<usize>,
) -> PyResult<Bound<'py, PyDict>> {
    let eos = equation_of_state(
        eos,
        profile_radius,
        profile_temperature,
        centre,
        gamma,
        temperature_max,
    )?;
    let gas = Gas {
        position: as_points(&pos, "pos")?,
        velocity: as_points(&vel, "vel")?,
        mass: as_values(&mass, "mass")?,
        thermal: as_values(&thermal, "thermal")?,
    };
    let smoothing = match &h {
        Some(array) => Some(as_values(array, "h")?),
        None => None,
    };
    let params = SphParams { n_neighbours, alpha, beta, viscosity_eta, balsara, two_d };
    let result = py
        .detach(|| with_threads(threads, || hydro(gas, smoothing, &eos, kelvin_per_c2, &params)))?
        .map_err(to_py_err)?;
    let out = PyDict::new(py);
    let n = result.pressure.len();
    out.set_item("h", result.density.h.into_pyarray(py))?;
    out.set_item("rho", result.density.rho.into_pyarray(py))?;
    out.set_item("div_v", result.density.div_v.into_pyarray(py))?;
    out.set_item("curl_v", result.density.curl_v.into_pyarray(py))?;
    out.set_item("pressure", result.pressure.into_pyarray(py))?;
    out.set_item("sound_speed", result.sound_speed.into_pyarray(py))?;
    out.set_item("temperature", result.temperature.into_pyarray(py))?;
    let acc: Vec<f64> = result.forces.acceleration.into_iter().flatten().collect();
    out.set_item("acc", acc.into_pyarray(py).reshape([n, 3])?)?;
    out.set_item("du_dt", result.forces.du_dt.into_pyarray(py))?;
    out.set_item("balsara", result.forces.balsara.into_pyarray(py))?;
    out.set_item("mu_max", result.forces.mu_max.into_pyarray(py))?;
    Ok(out)
}

/// Smoothing lengths alone: half the distance to the n-th nearest other particle.
#[pyfunction]
#[pyo3(signature = (pos, n_neighbours, threads=None))]
fn sph_smoothing_lengths<'py>(
    py: Python<'py>,
    pos: PyReadonlyArray2<'py, f64>,
    n_neighbours: usize,
    threads: Option<usize>,
) -> PyResult<Bound<'py, PyArray1<f64>>> {
    let pos = as_points(&pos, "pos")?;
    let h = py
        .detach(|| with_threads(threads, || engine::sph::smoothing_lengths(pos, n_neighbours)))?
        .map_err(to_py_err)?;
    Ok(h.into_pyarray(py))
}

/// Internal energy after cooling alone for `dt` (exact exponential decay, floored).
#[pyfunction]
#[pyo3(signature = (pos, u, dt, floor, cooling_time=None, cooling_beta=None, star_mass=1.0, centre=[0.0, 0.0, 0.0]))]
#[allow(clippy::too_many_arguments)]
fn cooled_internal_energy<'py>(
    py: Python<'py>,
    pos: PyReadonlyArray2<'py, f64>,
    u: PyReadonlyArray1<'py, f64>,
    dt: f64,
    floor: PyReadonlyArray1<'py, f64>,
    cooling_time: Option<f64>,
    cooling_beta: Option<f64>,
    star_mass: f64,
    centre: [f64; 3],
) -> PyResult<Bound<'py, PyArray1<f64>>> {
    let cooling = match (cooling_time, cooling_beta) {
        (Some(time), None) => Cooling::Constant { time },
        (None, Some(beta)) => Cooling::Beta { beta, star_mass, centre },
        (None, None) => Cooling::None,
        _ => {
            return Err(InvalidArgumentError::new_err(
                "cooling_time: give either cooling_time or cooling_beta, not both",
            ))
        }
    };
    cooling.check().map_err(to_py_err)?;
    let (pos, u, floor) =
        (as_points(&pos, "pos")?, as_values(&u, "u")?, as_values(&floor, "floor")?);
    if u.len() != pos.len() || floor.len() != pos.len() {
        return Err(InvalidArgumentError::new_err("u: u, floor and pos must have the same length"));
    }
    let out: Vec<f64> = (0..u.len()).map(|i| cooling.cooled(pos[i], u[i], dt, floor[i])).collect();
    Ok(out.into_pyarray(py))
}

/// The render rules of SPEC §9, by the name the Python side passes.
enum Deposition {
    Splatter,
    Pointlike,
}

impl Deposition {
    fn named(mode: &str) -> PyResult<Deposition> {
        match mode {
            "splatter" => Ok(Deposition::Splatter),
            "pointlike" => Ok(Deposition::Pointlike),
            other => Err(InvalidArgumentError::new_err(format!(
                "mode: unknown deposition {other:?} (expected \"splatter\" or \"pointlike\")"
            ))),
        }
    }
}

/// Deposits projected particles (pixel units) into a (height, width) image.
#[pyfunction]
#[pyo3(signature = (u, v, h, weight, width, height, mode, threads=None))]
#[allow(clippy::too_many_arguments)]
fn render_deposit<'py>(
    py: Python<'py>,
    u: PyReadonlyArray1<'py, f64>,
    v: PyReadonlyArray1<'py, f64>,
    h: PyReadonlyArray1<'py, f64>,
    weight: PyReadonlyArray1<'py, f64>,
    width: usize,
    height: usize,
    mode: &str,
    threads: Option<usize>,
) -> PyResult<Bound<'py, PyArray2<f64>>> {
    let projected = engine::render::PixelParticles {
        u: as_values(&u, "u")?,
        v: as_values(&v, "v")?,
        h: as_values(&h, "h")?,
        weight: as_values(&weight, "weight")?,
    };
    let image = match Deposition::named(mode)? {
        Deposition::Splatter => py.detach(|| {
            with_threads(threads, || engine::render::splatter(&projected, width, height))
        })?,
        Deposition::Pointlike => engine::render::pointlike(&projected, width, height),
    }
    .map_err(to_py_err)?;
    image.into_pyarray(py).reshape([height, width])
}

/// Projects gas (positions and h in AU) through an orthographic camera and
/// deposits `weight` into a (height, width) image: the whole render in one call.
#[pyfunction]
#[pyo3(signature = (pos, h, weight, rotation, centre, pixel_au, width, height, half_depth_au, mode, selection=None, threads=None))]
#[allow(clippy::too_many_arguments)]
fn render_view<'py>(
    py: Python<'py>,
    pos: PyReadonlyArray2<'py, f64>,
    h: PyReadonlyArray1<'py, f64>,
    weight: PyReadonlyArray1<'py, f64>,
    rotation: [[f64; 3]; 3],
    centre: [f64; 3],
    pixel_au: f64,
    width: usize,
    height: usize,
    half_depth_au: f64,
    mode: &str,
    selection: Option<PyReadonlyArray1<'py, bool>>,
    threads: Option<usize>,
) -> PyResult<Bound<'py, PyArray2<f64>>> {
    let camera =
        engine::render::Camera { rotation, centre, pixel_au, width, height, half_depth_au };
    let (pos, h, weight) =
        (as_points(&pos, "pos")?, as_values(&h, "h")?, as_values(&weight, "weight")?);
    let mask = match &selection {
        Some(array) => Some(
            array
                .as_slice()
                .map_err(|_| InvalidArgumentError::new_err("selection: must be C-contiguous"))?,
        ),
        None => None,
    };
    let scene = engine::render::Scene { position: pos, h, weight, selected: mask };
    let image = match Deposition::named(mode)? {
        Deposition::Splatter => py.detach(|| with_threads(threads, || camera.splatter(&scene)))?,
        Deposition::Pointlike => camera.pointlike(&scene),
    }
    .map_err(to_py_err)?;
    image.into_pyarray(py).reshape([height, width])
}

/// The tabulated projected kernel π h² Σ/m at q = r/h (for tests and users).
#[pyfunction]
fn projected_kernel<'py>(py: Python<'py>, q: Vec<f64>) -> Bound<'py, PyArray1<f64>> {
    let table = engine::render::ProjectedKernel::get();
    q.into_iter().map(|x| table.at(x)).collect::<Vec<f64>>().into_pyarray(py)
}

/// Number of threads the engine uses when no thread count is given.
#[pyfunction]
fn default_thread_count() -> usize {
    rayon::current_num_threads()
}

/// The fields of each parameter struct the engine reads, by run-file
/// section (and "context": what Python resolves first).
#[pyfunction]
fn parameter_fields(py: Python<'_>) -> PyResult<Bound<'_, PyDict>> {
    parameters::declared_fields(py)
}

#[pymodule]
fn _engine(m: &Bound<'_, PyModule>) -> PyResult<()> {
    keep_freed_memory();
    m.add("InvalidArgumentError", m.py().get_type::<InvalidArgumentError>())?;
    m.add("NumericalError", m.py().get_type::<NumericalError>())?;
    m.add_class::<simulation::Engine>()?;
    m.add("MAX_RUNG_LIMIT", engine::integrator::MAX_RUNG_LIMIT)?;
    m.add("MULTIPOLE_ORDER", engine::multipole::ORDER)?;
    let criteria: Vec<&str> = engine::timestep::Criterion::ALL.iter().map(|c| c.name()).collect();
    m.add("TIMESTEP_CRITERIA", criteria)?;
    m.add_function(wrap_pyfunction!(gravity_field, m)?)?;
    m.add_function(wrap_pyfunction!(default_thread_count, m)?)?;
    m.add_function(wrap_pyfunction!(sph_hydro, m)?)?;
    m.add_function(wrap_pyfunction!(sph_smoothing_lengths, m)?)?;
    m.add_function(wrap_pyfunction!(cooled_internal_energy, m)?)?;
    m.add_function(wrap_pyfunction!(render_deposit, m)?)?;
    m.add_function(wrap_pyfunction!(render_view, m)?)?;
    m.add_function(wrap_pyfunction!(projected_kernel, m)?)?;
    m.add_function(wrap_pyfunction!(parameter_fields, m)?)?;
    Ok(())
}
