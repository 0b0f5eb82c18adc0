//! AFL++ target: `impedancegpt::fuzzing::batch` on every input.

fn main() {
    afl::fuzz!(|data: &[u8]| {
        impedancegpt::fuzzing::batch(data);
    });
}
