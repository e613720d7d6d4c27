//! The mutator of the robustness suite, shared by the readers' half
//! (`crates/cli/tests/fuzz_readers.rs`) and the commands' half
//! (`crates/cli/tests/fuzz_cli.rs`): seeded random edits of a
//! valid input's bytes.

use proptest::prelude::*;
use proptest::test_runner::{Config, RngSeed};

/// Tokens the mutator inserts: each broke or could break a reader.
pub const TOKENS: &[&[u8]] = &[
    b"nan",
    b"inf",
    b"-inf",
    b"-1",
    b"1e308",
    b"-1e308",
    b"1e-320",
    b"99999999999999999999",
    b"4294967296",
    b"\"",
    b"\n",
    b",",
    b" ",
    b"\t",
    b"#",
    b"&a [1, 2]",
    b"*a",
    b"(",
    b")",
    b"{",
    b"}",
    b":",
    b"0x10",
    b"\xff\xfe",
    b"\0",
];

/// Up to `max_ops` mutations, each (kind, position, byte).
pub fn mutations(max_ops: usize) -> impl Strategy<Value = Vec<(u8, u32, u8)>> {
    prop::collection::vec((0u8..7, any::<u32>(), any::<u8>()), 1..max_ops + 1)
}

/// Applies mutations: flip a bit, set a byte, insert a byte, delete up to 16 bytes, truncate,
/// duplicate up to 64 bytes, insert a token.
pub fn mutate(base: &[u8], ops: &[(u8, u32, u8)]) -> Vec<u8> {
    let mut b = base.to_vec();
    for &(op, pos, byte) in ops {
        let n = b.len();
        let i = pos as usize % (n + 1);
        match op {
            0 if i < n => b[i] ^= 1 << (byte % 8),
            1 if i < n => b[i] = byte,
            2 => b.insert(i, byte),
            3 => {
                let end = (i + 1 + usize::from(byte % 16)).min(n);
                if i < end {
                    b.drain(i..end);
                }
            }
            4 => b.truncate(i),
            5 => {
                let end = (i + 1 + usize::from(byte % 64)).min(n);
                let chunk = b[i.min(n)..end.max(i.min(n))].to_vec();
                b.splice(i..i, chunk);
            }
            _ => {
                let tok = TOKENS[usize::from(byte) % TOKENS.len()];
                b.splice(i..i, tok.iter().copied());
            }
        }
    }
    b
}

/// `TERRAWATT_FUZZ_SCALE=k` runs k times the cases (CI runs the default, 1).
pub fn scale() -> u32 {
    std::env::var("TERRAWATT_FUZZ_SCALE").ok().and_then(|v| v.parse().ok()).unwrap_or(1)
}

/// A runner configuration: `cases` × [`scale`] cases from a fixed seed, nothing persisted.
pub fn config(cases: u32, seed: u64) -> Config {
    Config { cases: cases * scale(), rng_seed: RngSeed::Fixed(seed), failure_persistence: None, ..Config::default() }
}
