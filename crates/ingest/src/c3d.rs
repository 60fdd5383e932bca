//! C3D reader (points and force platforms).
//!
//! Not implemented yet: every call returns a clear error naming the file.

use crate::error::{IngestError, Location, Result};
use crate::markers::MarkerData;
use crate::plate::ForcePlate;
use std::path::Path;

/// What a C3D file yields: optional markers and the plates.
pub struct C3dTrial {
    /// Points as marker trajectories, when the file has points.
    pub markers: Option<MarkerData>,
    /// Force platforms.
    pub plates: Vec<ForcePlate>,
}

/// Reads a C3D file.
pub fn read_c3d(path: &Path) -> Result<C3dTrial> {
    Err(IngestError::format(
        path,
        Location::File,
        "a QTM TSV export (C3D reading is not available in this version)",
        "a C3D file",
    ))
}
