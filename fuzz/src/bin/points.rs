//! AFL++ target: `impedancegpt::fuzzing::points` on every input.

fn main() {
    afl::fuzz!(|data: &[u8]| {
        impedancegpt::fuzzing::points(data);
    });
}
