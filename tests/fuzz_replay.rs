//! One short pass of every fuzz target in CI (the long coverage-guided runs
//! are `scripts/fuzz.sh`): each committed seed in `fuzz/corpus/<target>/`
//! and every input that ever crashed (`fuzz/regressions/<target>/`) is fed
//! to the target's property check, then 1 000 seeded mutations of the seeds
//! (bit flips, byte changes, cuts, splices, repeats). A panic fails the test
//! and names the input.

use impedancegpt::fuzzing::TARGETS;
use rand::{Rng, SeedableRng};
use std::path::Path;

/// Mutations tried per target.
const MUTATIONS: usize = 1000;

fn inputs(dir: &Path) -> Vec<(String, Vec<u8>)> {
    let Ok(entries) = std::fs::read_dir(dir) else {
        return Vec::new();
    };
    let mut out: Vec<(String, Vec<u8>)> = entries
        .filter_map(Result::ok)
        .filter(|e| e.path().is_file())
        .map(|e| {
            let p = e.path();
            (
                p.display().to_string(),
                std::fs::read(&p).expect("readable"),
            )
        })
        .collect();
    out.sort();
    out
}

fn mutate(rng: &mut rand::rngs::StdRng, seeds: &[(String, Vec<u8>)]) -> Vec<u8> {
    let mut d = seeds[rng.random_range(0..seeds.len())].1.clone();
    for _ in 0..rng.random_range(1..=4) {
        if d.is_empty() {
            d.push(rng.random());
            continue;
        }
        let i = rng.random_range(0..d.len());
        match rng.random_range(0..6) {
            0 => d[i] ^= 1 << rng.random_range(0..8),
            1 => d[i] = rng.random(),
            2 => d.truncate(i),
            3 => {
                let other = &seeds[rng.random_range(0..seeds.len())].1;
                let j = rng.random_range(0..=other.len());
                d.splice(i.., other[j..].iter().copied());
            }
            4 => {
                let end = (i + rng.random_range(1..16)).min(d.len());
                let piece: Vec<u8> = d[i..end].to_vec();
                d.splice(i..i, piece);
            }
            _ => {
                let digits = b"-0.1e309 9";
                d.insert(i, digits[rng.random_range(0..digits.len())]);
            }
        }
    }
    d
}

#[test]
fn every_fuzz_target_survives_its_corpus_regressions_and_mutations() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("fuzz");
    let mut failures = Vec::new();
    for (name, check) in TARGETS {
        let seeds = inputs(&root.join("corpus").join(name));
        assert!(!seeds.is_empty(), "no seeds in fuzz/corpus/{name}");
        let known = seeds
            .iter()
            .chain(&inputs(&root.join("regressions").join(name)))
            .cloned()
            .collect::<Vec<_>>();
        for (path, data) in &known {
            if std::panic::catch_unwind(|| check(data)).is_err() {
                failures.push(format!("{name}: {path}"));
            }
        }
        let mut rng = rand::rngs::StdRng::seed_from_u64(0x1A2B);
        for k in 0..MUTATIONS {
            let data = mutate(&mut rng, &seeds);
            if std::panic::catch_unwind(|| check(&data)).is_err() {
                failures.push(format!(
                    "{name}: mutation {k}: {:?}",
                    String::from_utf8_lossy(&data)
                ));
            }
        }
    }
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}
