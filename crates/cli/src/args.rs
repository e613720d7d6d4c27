//! Typed values of the command line: `--seeds A..B` and `--shard K/N`, parsed by clap so that a
//! malformed one is a usage error naming the option (exit 2) before any work.

use terrawatt_experiments::{SeedRange, Shard};

fn whole(text: &str, what: &str) -> Result<u64, String> {
    text.trim().parse().map_err(|_| format!("{what} {text:?} is not a whole number"))
}

/// `A..B`, half-open and non-empty.
pub fn seed_range(text: &str) -> Result<SeedRange, String> {
    let (a, b) = text.split_once("..").ok_or_else(|| format!("expected A..B (half-open), got {text:?}"))?;
    SeedRange::new(whole(a, "A")?, whole(b, "B")?).map_err(|e| e.to_string())
}

/// `K/N`, with `1 ≤ K ≤ N`.
pub fn shard(text: &str) -> Result<Shard, String> {
    let (k, n) = text.split_once('/').ok_or_else(|| format!("expected K/N, got {text:?}"))?;
    Shard::new(whole(k, "K")?, whole(n, "N")?).map_err(|e| e.to_string())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn seeds_and_shards() {
        assert_eq!(seed_range("0..200").unwrap(), SeedRange::new(0, 200).unwrap());
        assert_eq!(seed_range(" 3 .. 9 ").unwrap().len(), 6);
        for bad in ["5..5", "5..2", "a..b", "3", "-1..4", "1...4"] {
            assert!(seed_range(bad).is_err(), "{bad}");
        }
        assert!(seed_range("5..2").unwrap_err().contains("5..2 is empty"));
        assert_eq!(shard("2/4").unwrap(), Shard::new(2, 4).unwrap());
        for bad in ["0/4", "5/4", "1/0", "1", "a/b", "1/2/3"] {
            assert!(shard(bad).is_err(), "{bad}");
        }
    }
}
