//! One Python exception class per kind of core error, all under `PosefieldError`.

use posefield_core::Error;
use pyo3::create_exception;
use pyo3::exceptions::PyException;
use pyo3::prelude::*;

create_exception!(
    _core,
    PosefieldError,
    PyException,
    "Base class of every posefield error."
);
create_exception!(
    _core,
    BvhError,
    PosefieldError,
    "A BVH file that does not follow the format."
);
create_exception!(
    _core,
    GltfError,
    PosefieldError,
    "A glTF file that does not follow the format, or holds what posefield cannot read."
);
create_exception!(
    _core,
    RigError,
    PosefieldError,
    "A rig posefield cannot work with."
);
create_exception!(
    _core,
    DatabaseError,
    PosefieldError,
    "A pose database file that cannot be used."
);
create_exception!(
    _core,
    InvalidInputError,
    PosefieldError,
    "A value that cannot be used."
);
create_exception!(
    _core,
    MismatchError,
    PosefieldError,
    "Two inputs that must agree do not."
);
create_exception!(
    _core,
    FileError,
    PosefieldError,
    "A file that cannot be read or written."
);

/// Maps a core error to its Python exception.
pub fn to_py(err: Error) -> PyErr {
    let message = err.to_string();
    match err {
        Error::Bvh { .. } => BvhError::new_err(message),
        Error::Gltf { .. } => GltfError::new_err(message),
        Error::Io { .. } => FileError::new_err(message),
        Error::Rig(_) => RigError::new_err(message),
        Error::Database { .. } => DatabaseError::new_err(message),
        Error::InvalidInput(_) | Error::WrongLength(_) => InvalidInputError::new_err(message),
        Error::Mismatch(_) => MismatchError::new_err(message),
    }
}

/// `Result<T, Error>` to `PyResult<T>`.
pub trait IntoPy<T> {
    fn py_err(self) -> PyResult<T>;
}

impl<T> IntoPy<T> for Result<T, Error> {
    fn py_err(self) -> PyResult<T> {
        self.map_err(to_py)
    }
}

pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    let py = m.py();
    m.add("PosefieldError", py.get_type::<PosefieldError>())?;
    m.add("BvhError", py.get_type::<BvhError>())?;
    m.add("GltfError", py.get_type::<GltfError>())?;
    m.add("RigError", py.get_type::<RigError>())?;
    m.add("DatabaseError", py.get_type::<DatabaseError>())?;
    m.add("InvalidInputError", py.get_type::<InvalidInputError>())?;
    m.add("MismatchError", py.get_type::<MismatchError>())?;
    m.add("FileError", py.get_type::<FileError>())?;
    Ok(())
}
