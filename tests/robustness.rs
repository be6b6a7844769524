//! No panic on any diagram text: every shipped diagram is truncated and mutated byte by byte (a deterministic
//! generator), and each variant is loaded, compiled and, when it compiles, simulated briefly. Errors are
//! expected; a panic is a failure.

use std::panic::{AssertUnwindSafe, catch_unwind};
use std::path::Path;

use glide::core::{Context, simulate};
use glide::diagram::{LoadOptions, load_str};

/// A small linear congruential generator (Knuth's MMIX constants): deterministic, no dependency.
struct Lcg(u64);

impl Lcg {
    fn next(&mut self, n: usize) -> usize {
        self.0 = self
            .0
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        ((self.0 >> 33) as usize) % n.max(1)
    }
}

const TOKENS: &[&str] = &[
    "(",
    ")",
    "[",
    "]",
    "{",
    "}",
    ",",
    ":",
    "\"",
    "-1",
    "1e308",
    "NaN",
    "inf",
    "0",
    "Var(\"x\")",
    "Sum",
    "Gain",
    "\"a.y[9]\"",
    "//",
    "/*",
    "r#\"",
    "'",
    "\\",
    "é",
];

fn try_one(name: &str, text: &str, dir: &Path, reg: &glide::core::Registry) {
    let r = catch_unwind(AssertUnwindSafe(|| {
        if let Ok(l) = load_str(name, text, dir, reg, &LoadOptions::default()) {
            let mut o = l.options;
            o.start_time = 0.0;
            o.stop_time = o.stop_time.clamp(0.0, 0.05);
            o.output_interval = Some(0.01);
            if o.solver.step.is_some_and(|h| h < 1e-4) {
                o.solver.step = Some(1e-4);
            }
            let mut ctx = Context::new(&l.model);
            let _ = simulate(&l.model, &mut ctx, &o, &mut ());
        }
    }));
    assert!(r.is_ok(), "panic on a variant of {name}:\n{text}");
}

#[test]
fn mutated_diagrams_never_panic() {
    let reg = glide::registry().unwrap();
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("diagrams");
    let mut rng = Lcg(0x5eed);
    let mut cases = 0;
    for entry in std::fs::read_dir(&dir).unwrap() {
        let p = entry.unwrap().path();
        if p.extension().is_none_or(|e| e != "ron") {
            continue;
        }
        let name = p.file_name().unwrap().to_string_lossy().into_owned();
        let text = std::fs::read_to_string(&p).unwrap();
        // Truncation points (on char boundaries) every 11 bytes, or 200 of them in a longer file.
        for cut in (0..text.len())
            .step_by((text.len() / 200).max(11))
            .filter(|&i| text.is_char_boundary(i))
        {
            try_one(&name, &text[..cut], &dir, &reg);
            cases += 1;
        }
        // Random deletions, insertions of tokens, and duplications of slices.
        for _ in 0..300 {
            let mut t = text.clone();
            for _ in 0..1 + rng.next(3) {
                let mut i = rng.next(t.len());
                while !t.is_char_boundary(i) {
                    i -= 1;
                }
                match rng.next(3) {
                    0 => {
                        let mut j = (i + 1 + rng.next(8)).min(t.len());
                        while !t.is_char_boundary(j) {
                            j += 1;
                        }
                        t.replace_range(i..j, "");
                    }
                    1 => t.insert_str(i, TOKENS[rng.next(TOKENS.len())]),
                    _ => {
                        let mut j = (i + rng.next(40)).min(t.len());
                        while !t.is_char_boundary(j) {
                            j += 1;
                        }
                        let s = t[i..j].to_string();
                        t.insert_str(j, &s);
                    }
                }
            }
            try_one(&name, &t, &dir, &reg);
            cases += 1;
        }
    }
    assert!(cases > 1500, "{cases} variants tried");
}
