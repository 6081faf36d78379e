//! The one place where engine errors become Python exceptions.

use engine::EngineError;
use pyo3::create_exception;
use pyo3::exceptions::PyValueError;
use pyo3::PyErr;

create_exception!(
    _engine,
    InvalidArgumentError,
    PyValueError,
    "An argument passed to the engine is malformed or out of range."
);

create_exception!(
    _engine,
    NumericalError,
    pyo3::exceptions::PyRuntimeError,
    "The integration broke down: particles became NaN or infinite."
);

/// Converts an engine error into its Python exception.
pub fn to_py_err(error: EngineError) -> PyErr {
    match error {
        EngineError::InvalidArgument { .. } => InvalidArgumentError::new_err(error.to_string()),
        EngineError::NumericalBreakdown { .. } => NumericalError::new_err(error.to_string()),
    }
}
