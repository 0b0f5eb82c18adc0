//! AFL++ target: `impedancegpt::fuzzing::camera` on every input.

fn main() {
    afl::fuzz!(|data: &[u8]| {
        impedancegpt::fuzzing::camera(data);
    });
}
