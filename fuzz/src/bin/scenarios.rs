//! AFL++ target: `impedancegpt::fuzzing::scenarios` on every input.

fn main() {
    afl::fuzz!(|data: &[u8]| {
        impedancegpt::fuzzing::scenarios(data);
    });
}
