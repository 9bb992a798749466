//! The application's error: a message already worded for the user (the file, the place, the fix).

use std::path::Path;

/// An application error, already worded for the user.
#[derive(Debug)]
pub struct AppError(pub String);

impl std::fmt::Display for AppError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.0)
    }
}

impl std::error::Error for AppError {}

impl From<crate::scene::SceneError> for AppError {
    fn from(e: crate::scene::SceneError) -> Self {
        AppError(e.to_string())
    }
}

/// An I/O error on `path` while trying to `what` ("write", "create the output folder").
pub fn io_error(path: &Path, what: &str, e: std::io::Error) -> AppError {
    AppError(format!("{}: cannot {what}: {e}", path.display()))
}
