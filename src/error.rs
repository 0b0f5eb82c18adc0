//! Exit-code classes shared by every command (docs/exit-codes.md): 0 success, 1 the
//! mission ran but failed its goal, 2 bad input or usage, 3 an external service
//! failed after retries. The core returns typed errors; the command layer wraps
//! them in [`CliError`] once, with context, and `main` maps the class to the
//! process exit code. This module must not print anything.

use std::fmt;

/// Which exit code an error maps to.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ErrorClass {
    /// The mission ran but failed (collision, goal not reached, aborted): exit 1.
    MissionFailed,
    /// Bad input, a bad file, bad usage: exit 2.
    Input,
    /// An external service (VLM server, radio) failed after retries: exit 3.
    External,
}

impl ErrorClass {
    pub fn exit_code(self) -> u8 {
        match self {
            ErrorClass::MissionFailed => 1,
            ErrorClass::Input => 2,
            ErrorClass::External => 3,
        }
    }
}

/// An error that knows its exit code. Display prints the whole chain on one line.
#[derive(Debug)]
pub struct CliError {
    pub class: ErrorClass,
    pub error: anyhow::Error,
}

impl fmt::Display for CliError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{:#}", self.error)
    }
}

impl std::error::Error for CliError {}

/// Mark an error as bad input (exit 2).
pub fn input(error: impl Into<anyhow::Error>) -> anyhow::Error {
    anyhow::Error::new(CliError {
        class: ErrorClass::Input,
        error: error.into(),
    })
}

/// Mark an error as an external-service failure (exit 3).
pub fn external(error: impl Into<anyhow::Error>) -> anyhow::Error {
    anyhow::Error::new(CliError {
        class: ErrorClass::External,
        error: error.into(),
    })
}

/// Mark an error as a failed mission (exit 1).
pub fn mission_failed(error: impl Into<anyhow::Error>) -> anyhow::Error {
    anyhow::Error::new(CliError {
        class: ErrorClass::MissionFailed,
        error: error.into(),
    })
}

/// The exit class of an error chain: the first [`CliError`] found in it, else
/// `Input` (an unclassified error is most often a bad argument or file).
pub fn class_of(error: &anyhow::Error) -> ErrorClass {
    error
        .chain()
        .find_map(|e| e.downcast_ref::<CliError>().map(|c| c.class))
        .unwrap_or(ErrorClass::Input)
}

#[cfg(test)]
mod tests {
    use super::*;
    use anyhow::Context;

    #[test]
    fn class_survives_context() {
        let e: anyhow::Error = Err::<(), _>(external(anyhow::anyhow!("server down")))
            .context("asking the VLM")
            .unwrap_err();
        assert_eq!(class_of(&e), ErrorClass::External);
        assert_eq!(class_of(&anyhow::anyhow!("plain")), ErrorClass::Input);
        assert_eq!(
            class_of(&mission_failed(anyhow::anyhow!("x"))).exit_code(),
            1
        );
    }
}
