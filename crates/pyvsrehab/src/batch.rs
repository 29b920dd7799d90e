//! How `robot_kin::batch`'s errors reach Python: the batch kernels themselves (rows split over
//! a rayon pool, GIL released by the callers) are `robot_kin`'s; a batch error names its row, a
//! refused thread count is an `InputError`.

use crate::errors::{err, Kind, ToPyErr};
use pyo3::PyErr;
use robot_kin::batch::{BatchError, PoolError};
use robot_kin::KinError;

impl ToPyErr for BatchError {
    fn to_py(self) -> PyErr {
        let kind = match &self {
            BatchError::Kinematics {
                source: KinError::InvalidArgument { .. },
                ..
            } => Kind::Input,
            BatchError::Kinematics { .. } => Kind::Kinematics,
            BatchError::Shaping { .. } => Kind::Shaping,
            _ => Kind::Input,
        };
        err(kind, self.to_string())
    }
}

impl ToPyErr for PoolError {
    fn to_py(self) -> PyErr {
        err(Kind::Input, self.to_string())
    }
}
