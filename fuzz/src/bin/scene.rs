//! AFL++ target: `impedancegpt::fuzzing::scene` on every input.

fn main() {
    afl::fuzz!(|data: &[u8]| {
        impedancegpt::fuzzing::scene(data);
    });
}
