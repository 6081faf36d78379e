//! The engine's simulation state as a Python object: arrays in and out as
//! numpy, parameters as the run file's sections (see `parameters`), one base step per call with the GIL released.

use engine::integrator::{CircularOrbit, Diagnostics, GasFields, Motion, System};
use numpy::{IntoPyArray, PyArray1, PyArrayMethods, PyReadonlyArray1, PyReadonlyArray2};
use pyo3::prelude::*;
use pyo3::types::PyDict;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::time::Duration;

use crate::error::{to_py_err, InvalidArgumentError};
use crate::parameters::{engine_parameters, unknown_key};
use crate::{as_points, as_values, with_threads};

/// What a long engine call and the thread waiting for it share: whether to
/// stop, and how far the work has got (the bits of an f64 fraction).
#[derive(Default)]
struct Watch {
    stopping: AtomicBool,
    done: AtomicU64,
}

impl Watch {
    /// Records the fraction done; says whether to stop.
    fn report(&self, fraction: f64) -> bool {
        self.done.store(fraction.to_bits(), Ordering::Relaxed);
        self.stopping.load(Ordering::Relaxed)
    }
}

/// Runs `work` on another thread while this one, with the GIL released
/// between looks, calls `poll` with the fraction done every 50 ms (it may
/// run Python code, such as signal handlers, and says whether to stop); once
/// it says yes, or fails, `work` is told to stop. Its error, if any, comes
/// back after `work` has ended.
fn interruptible<T: Send>(
    py: Python<'_>,
    mut poll: impl FnMut(Python<'_>, f64) -> PyResult<bool>,
    work: impl FnOnce(&Watch) -> T + Send,
) -> PyResult<T> {
    let (watch, finished) = (Watch::default(), AtomicBool::new(false));
    let waiting = std::thread::current();
    let mut failure = None;
    let result = std::thread::scope(|scope| {
        let worker = scope.spawn(|| {
            let result = work(&watch);
            finished.store(true, Ordering::Release);
            waiting.unpark();
            result
        });
        while !finished.load(Ordering::Acquire) {
            py.detach(|| std::thread::park_timeout(POLL));
            if finished.load(Ordering::Acquire) || watch.stopping.load(Ordering::Relaxed) {
                continue;
            }
            match poll(py, f64::from_bits(watch.done.load(Ordering::Relaxed))) {
                Ok(false) => {}
                Ok(true) => watch.stopping.store(true, Ordering::Relaxed),
                Err(error) => {
                    failure = Some(error);
                    watch.stopping.store(true, Ordering::Relaxed);
                }
            }
        }
        worker.join().unwrap_or_else(|panic| std::panic::resume_unwind(panic))
    });
    match failure {
        Some(error) => Err(error),
        None => Ok(result),
    }
}

/// How often a long engine call lets Python run its signal handlers.
const POLL: Duration = Duration::from_millis(50);

fn item<'py>(dict: &Bound<'py, PyDict>, family: &str, key: &str) -> PyResult<Bound<'py, PyAny>> {
    dict.get_item(key)?
        .ok_or_else(|| InvalidArgumentError::new_err(format!("{family}: missing array {key:?}")))
}

fn vectors(dict: &Bound<'_, PyDict>, family: &str, key: &str) -> PyResult<Vec<[f64; 3]>> {
    let array: PyReadonlyArray2<f64> = item(dict, family, key)?.extract()?;
    Ok(as_points(&array, key)?.to_vec())
}

fn values(dict: &Bound<'_, PyDict>, family: &str, key: &str) -> PyResult<Vec<f64>> {
    let array: PyReadonlyArray1<f64> = item(dict, family, key)?.extract()?;
    Ok(as_values(&array, key)?.to_vec())
}

fn motion(dict: &Bound<'_, PyDict>, family: &str, full: bool) -> PyResult<Motion> {
    let id: Vec<i64> =
        item(dict, family, "id")?.extract::<PyReadonlyArray1<i64>>()?.as_slice()?.to_vec();
    let mut m = Motion::new(
        id,
        values(dict, family, "mass")?,
        values(dict, family, "softening")?,
        vectors(dict, family, "pos")?,
        vectors(dict, family, "vel")?,
    );
    if full {
        m.acceleration = vectors(dict, family, "acc")?;
        m.potential = values(dict, family, "potential")?;
        m.rung =
            item(dict, family, "rung")?.extract::<PyReadonlyArray1<u8>>()?.as_slice()?.to_vec();
    }
    Ok(m)
}

/// Refuses a dict with a key outside `known` (a misspelt array would be ignored).
fn known_keys(dict: &Bound<'_, PyDict>, family: &str, known: &[&str]) -> PyResult<()> {
    if let Some(key) = unknown_key(dict, known)? {
        return Err(InvalidArgumentError::new_err(format!(
            "{family}: unknown array {key:?} (expected {})",
            known.join(", ")
        )));
    }
    Ok(())
}

/// The bodies' `fixed_orbit` flags (a u8 array of 0 and 1).
fn fixed_orbit_flags(dict: &Bound<'_, PyDict>) -> PyResult<Vec<bool>> {
    let array: PyReadonlyArray1<u8> = item(dict, "bodies", "fixed_orbit")?.extract()?;
    array
        .as_slice()?
        .iter()
        .map(|&flag| match flag {
            0 => Ok(false),
            1 => Ok(true),
            other => Err(InvalidArgumentError::new_err(format!(
                "bodies: fixed_orbit holds {other} (expected 0 or 1)"
            ))),
        })
        .collect()
}

/// The bodies' fixed orbits from the arrays `array` gives (`ORBIT_ARRAYS`).
fn fixed_orbits(dict: &Bound<'_, PyDict>) -> PyResult<Vec<Option<CircularOrbit>>> {
    let flags = fixed_orbit_flags(dict)?;
    let columns: Vec<Vec<f64>> = ORBIT_ARRAYS[1..]
        .iter()
        .map(|name| values(dict, "bodies", name))
        .collect::<PyResult<_>>()?;
    for (name, column) in ORBIT_ARRAYS[1..].iter().zip(&columns) {
        if column.len() != flags.len() {
            return Err(InvalidArgumentError::new_err(format!(
                "bodies: {name} has {} entries but fixed_orbit has {}",
                column.len(),
                flags.len()
            )));
        }
    }
    Ok(flags
        .iter()
        .enumerate()
        .map(|(k, &fixed)| {
            fixed.then(|| CircularOrbit {
                radius: columns[0][k],
                angular_speed: columns[1][k],
                phase: columns[2][k],
                epoch: columns[3][k],
            })
        })
        .collect())
}

/// The fixed orbits as arrays by name (`ORBIT_ARRAYS`; zeros for free bodies).
fn orbit_array<'py>(
    py: Python<'py>,
    orbits: &[Option<CircularOrbit>],
    name: &str,
) -> Option<Bound<'py, PyAny>> {
    let column = |f: fn(&CircularOrbit) -> f64| -> Bound<'py, PyAny> {
        orbits
            .iter()
            .map(|o| o.as_ref().map_or(0.0, f))
            .collect::<Vec<f64>>()
            .into_pyarray(py)
            .into_any()
    };
    Some(match name {
        "fixed_orbit" => orbits
            .iter()
            .map(|o| u8::from(o.is_some()))
            .collect::<Vec<u8>>()
            .into_pyarray(py)
            .into_any(),
        "orbit_radius" => column(|o| o.radius),
        "orbit_angular_speed" => column(|o| o.angular_speed),
        "orbit_phase" => column(|o| o.phase),
        "orbit_epoch" => column(|o| o.epoch),
        _ => return None,
    })
}

/// The arrays every family carries, in the order `state` gives them.
const MOTION_ARRAYS: [&str; 8] =
    ["id", "mass", "softening", "pos", "vel", "acc", "potential", "rung"];

/// The bodies' fixed orbits (SPEC §8.11) in a checkpoint: the flag (u8),
/// then radius (AU), angular speed (rad per code time), phase (rad) at the
/// epoch (code time); `array_names` lists them, `state` does not.
const ORBIT_ARRAYS: [&str; 5] =
    ["fixed_orbit", "orbit_radius", "orbit_angular_speed", "orbit_phase", "orbit_epoch"];

/// The arrays `create` takes: each family's initial state.
const INITIAL_ARRAYS: [&str; 5] = ["id", "mass", "softening", "pos", "vel"];

/// One of a family's `MOTION_ARRAYS` as a numpy array (None for another name).
fn motion_array<'py>(
    py: Python<'py>,
    m: &Motion,
    name: &str,
) -> PyResult<Option<Bound<'py, PyAny>>> {
    let rows = |v: &[[f64; 3]]| -> PyResult<Bound<'py, PyAny>> {
        let flat: Vec<f64> = v.iter().flatten().copied().collect();
        Ok(flat.into_pyarray(py).reshape([v.len(), 3])?.into_any())
    };
    Ok(Some(match name {
        "id" => m.id.clone().into_pyarray(py).into_any(),
        "mass" => m.mass.clone().into_pyarray(py).into_any(),
        "softening" => m.softening.clone().into_pyarray(py).into_any(),
        "pos" => rows(&m.position)?,
        "vel" => rows(&m.velocity)?,
        "acc" => rows(&m.acceleration)?,
        "potential" => m.potential.clone().into_pyarray(py).into_any(),
        "rung" => m.rung.clone().into_pyarray(py).into_any(),
        _ => return Ok(None),
    }))
}

/// One family's arrays as a dict of numpy arrays.
fn motion_dict<'py>(py: Python<'py>, m: &Motion) -> PyResult<Bound<'py, PyDict>> {
    let out = PyDict::new(py);
    for name in MOTION_ARRAYS {
        if let Some(array) = motion_array(py, m, name)? {
            out.set_item(name, array)?;
        }
    }
    Ok(out)
}

fn diagnostics_dict<'py>(py: Python<'py>, d: &Diagnostics) -> PyResult<Bound<'py, PyDict>> {
    let out = PyDict::new(py);
    out.set_item("time", d.time)?;
    out.set_item("kinetic", d.kinetic)?;
    out.set_item("potential", d.potential)?;
    out.set_item("thermal", d.thermal)?;
    out.set_item("momentum", d.momentum.to_vec())?;
    out.set_item("angular_momentum", d.angular_momentum.to_vec())?;
    out.set_item("rung_counts", d.rung_counts.clone())?;
    let p = &d.profile;
    out.set_item("gravity_s", p.gravity_s)?;
    out.set_item("neighbours_s", p.neighbours_s)?;
    out.set_item("hydro_s", p.hydro_s)?;
    out.set_item("tree_s", p.tree_s)?;
    out.set_item("bookkeeping_s", p.bookkeeping_s)?;
    out.set_item("updates", p.updates)?;
    out.set_item("sub_steps", p.sub_steps)?;
    out.set_item("rebuilds", p.rebuilds)?;
    out.set_item("clamped", p.clamped)?;
    let rung_criteria: Vec<Vec<u64>> =
        p.rung_criteria.iter().map(|counts| counts.to_vec()).collect();
    out.set_item("rung_criteria", rung_criteria)?;
    out.set_item("wall_s", d.wall_s)?;
    Ok(out)
}

/// The state of a simulation, owned by the engine between calls.
#[pyclass(module = "protodisk._engine")]
pub struct Engine {
    system: System,
    threads: Option<usize>,
}

#[pymethods]
impl Engine {
    /// A new system from gas and bodies (dicts of arrays: id, mass, softening,
    /// pos, vel; gas adds thermal, bodies add fixed_orbit, a u8 array: 1 holds
    /// that planet on its circular orbit about the star, SPEC §8.11): forces
    /// and rungs are evaluated now. A missing or unknown array is refused.
    #[staticmethod]
    #[pyo3(signature = (gas, bodies, has_star, physics, numerics, context, time, threads=None))]
    #[allow(clippy::too_many_arguments)]
    fn create(
        py: Python<'_>,
        gas: &Bound<'_, PyDict>,
        bodies: &Bound<'_, PyDict>,
        has_star: bool,
        physics: &Bound<'_, PyDict>,
        numerics: &Bound<'_, PyDict>,
        context: &Bound<'_, PyDict>,
        time: f64,
        threads: Option<usize>,
    ) -> PyResult<Engine> {
        known_keys(gas, "gas", &[&INITIAL_ARRAYS[..], &["thermal"]].concat())?;
        known_keys(bodies, "bodies", &[&INITIAL_ARRAYS[..], &["fixed_orbit"]].concat())?;
        let (gas_motion, thermal) = (motion(gas, "gas", false)?, values(gas, "gas", "thermal")?);
        let fixed = fixed_orbit_flags(bodies)?;
        let bodies = motion(bodies, "bodies", false)?;
        let (physics, numerics) = engine_parameters(physics, numerics, context)?;
        let system = py
            .detach(|| {
                with_threads(threads, || {
                    System::with_fixed_orbits(
                        gas_motion, thermal, bodies, has_star, &fixed, physics, numerics, time,
                    )
                })
            })?
            .map_err(to_py_err)?;
        Ok(Engine { system, threads })
    }

    /// A system from a synchronised state (as `state()` gives it), unchanged.
    #[staticmethod]
    #[pyo3(signature = (gas, bodies, has_star, physics, numerics, context, time, base_steps, threads=None))]
    #[allow(clippy::too_many_arguments)]
    fn restore(
        gas: &Bound<'_, PyDict>,
        bodies: &Bound<'_, PyDict>,
        has_star: bool,
        physics: &Bound<'_, PyDict>,
        numerics: &Bound<'_, PyDict>,
        context: &Bound<'_, PyDict>,
        time: f64,
        base_steps: u64,
        threads: Option<usize>,
    ) -> PyResult<Engine> {
        let (physics, numerics) = engine_parameters(physics, numerics, context)?;
        let mut fields = GasFields::default();
        for (name, column) in fields.columns_mut() {
            *column = values(gas, "gas", name)?;
        }
        let system = System::restore(
            motion(gas, "gas", true)?,
            fields,
            motion(bodies, "bodies", true)?,
            fixed_orbits(bodies)?,
            has_star,
            physics,
            numerics,
            time,
            base_steps,
        )
        .map_err(to_py_err)?;
        Ok(Engine { system, threads })
    }

    /// Advances one base step; returns its diagnostics, or None when `stop`
    /// (anything with an `is_set()`, such as a threading.Event) was set
    /// during it: the base step is then abandoned and the state is as it was
    /// before it. Meanwhile, every 50 ms, Python's signal handlers run (so a
    /// Ctrl-C handler that sets `stop` is heard within a sub-step) and
    /// `progress`, if given, is called with the fraction of the base step done.
    #[pyo3(signature = (stop=None, progress=None))]
    fn advance<'py>(
        &mut self,
        py: Python<'py>,
        stop: Option<Bound<'py, PyAny>>,
        progress: Option<Bound<'py, PyAny>>,
    ) -> PyResult<Option<Bound<'py, PyDict>>> {
        let (system, threads) = (&mut self.system, self.threads);
        let poll = |py: Python<'_>, fraction: f64| -> PyResult<bool> {
            py.check_signals()?;
            if let Some(report) = &progress {
                report.call1((fraction,))?;
            }
            match &stop {
                Some(event) => event.call_method0("is_set")?.is_truthy(),
                None => Ok(false),
            }
        };
        let diagnostics = interruptible(py, poll, |watch| {
            with_threads(threads, || system.advance_unless(|fraction| watch.report(fraction)))
        })??
        .map_err(to_py_err)?;
        diagnostics.map(|d| diagnostics_dict(py, &d)).transpose()
    }

    /// Every array of the state: {"gas": {...}, "bodies": {...}}, gas in
    /// storage order (the bodies' fixed orbits, constant, are in `array`).
    fn state<'py>(&mut self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let gas = motion_dict(py, &self.system.gas)?;
        for (name, column) in self.system.gas_fields.columns_mut() {
            gas.set_item(name, column.clone().into_pyarray(py))?;
        }
        let out = PyDict::new(py);
        out.set_item("gas", gas)?;
        out.set_item("bodies", motion_dict(py, &self.system.bodies)?)?;
        Ok(out)
    }

    /// The names of the state's arrays: {"gas": [...], "bodies": [...]}, as `state` gives them.
    fn array_names<'py>(&mut self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let gas: Vec<&str> = MOTION_ARRAYS
            .iter()
            .copied()
            .chain(self.system.gas_fields.columns_mut().map(|(name, _)| name))
            .collect();
        let out = PyDict::new(py);
        out.set_item("gas", gas)?;
        out.set_item("bodies", [&MOTION_ARRAYS[..], &ORBIT_ARRAYS[..]].concat())?;
        Ok(out)
    }

    /// One array of the state (a copy), so that a checkpoint can be written
    /// one array at a time instead of holding a copy of the whole state.
    fn array<'py>(
        &mut self,
        py: Python<'py>,
        family: &str,
        name: &str,
    ) -> PyResult<Bound<'py, PyAny>> {
        let motion = match family {
            "gas" => &self.system.gas,
            "bodies" => &self.system.bodies,
            other => {
                return Err(InvalidArgumentError::new_err(format!(
                    "family: {other:?} (expected \"gas\" or \"bodies\")"
                )))
            }
        };
        if let Some(array) = motion_array(py, motion, name)? {
            return Ok(array);
        }
        if family == "bodies" {
            if let Some(array) = orbit_array(py, &self.system.fixed_orbits, name) {
                return Ok(array);
            }
        }
        if family == "gas" {
            for (column, values) in self.system.gas_fields.columns_mut() {
                if column == name {
                    return Ok(values.clone().into_pyarray(py).into_any());
                }
            }
        }
        Err(InvalidArgumentError::new_err(format!("{family}: no array {name:?}")))
    }

    /// Simulated time (code units).
    #[getter]
    fn time(&self) -> f64 {
        self.system.time
    }

    /// Base steps done since the start of the run.
    #[getter]
    fn base_steps(&self) -> u64 {
        self.system.base_steps
    }

    /// Starts recording every rung assignment (see `rung_log`).
    fn record_rungs(&mut self) {
        self.system.record_rungs();
    }

    /// Recorded rung assignments as columns: tick, base_step, id, old, new, limit.
    fn rung_log<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let log = self.system.rung_log.clone().unwrap_or_default();
        let out = PyDict::new(py);
        let column =
            |f: &dyn Fn(&engine::integrator::RungChange) -> f64| -> Bound<'py, PyArray1<f64>> {
                log.iter().map(f).collect::<Vec<f64>>().into_pyarray(py)
            };
        out.set_item("tick", column(&|c| c.tick as f64))?;
        out.set_item("base_step", column(&|c| c.base_step as f64))?;
        out.set_item("id", column(&|c| c.id as f64))?;
        out.set_item("old", column(&|c| c.old as f64))?;
        out.set_item("new", column(&|c| c.new as f64))?;
        out.set_item("limit", column(&|c| c.limit))?;
        Ok(out)
    }
}
