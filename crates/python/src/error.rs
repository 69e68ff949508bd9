//! The Python exception for files, beside the built-in `ValueError` and `TypeError`.

pyo3::create_exception!(
    _native,
    ModelFileError,
    pyo3::exceptions::PyOSError,
    "A model or physics file that cannot be read or is not what it should be."
);
