//! Test-size knobs read from the environment (`MISSION_LAYOUTS=300` and
//! the like), shared by the long-running integration tests.

/// `name` as a whole number, or `default` when it is not set. A value that
/// is not a whole number stops the test with its name, rather than quietly
/// running the default size.
pub fn env_u64(name: &str, default: u64) -> u64 {
    match std::env::var(name) {
        Ok(v) => v
            .trim()
            .parse()
            .unwrap_or_else(|_| panic!("{name}={v:?} is not a whole number")),
        Err(_) => default,
    }
}
