//! The sizes each scenario runs: `--n` as given (with K/M/G suffixes, or `past-binding`),
//! refused (or skipped) below a scenario's minimum, lowered to its limit with a note, and
//! refused when the memory available cannot hold the run (the default sizes are lowered to
//! what fits instead, with a note).

use super::scenarios::Scenario;
use crate::CliResult;

/// The bytes every Vulkan device can bind at once (the least `maxStorageBufferRange`).
pub(crate) const GUARANTEED_BINDING: u64 = 1 << 27;

/// What a size does that the memory available cannot hold.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Shortfall {
    /// Fails before anything runs: the size was asked for.
    Refuse,
    /// Runs at the largest round size that fits, with a note: the default sizes.
    Lower,
}

/// One size of `--n`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Size {
    /// This many items.
    Items(usize),
    /// For each scenario, the fewest items whose largest binding holds more than
    /// [`GUARANTEED_BINDING`] bytes: the smallest size that streams past one binding.
    PastBinding,
}

impl std::fmt::Display for Size {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Size::Items(n) => write!(f, "n = {n}"),
            Size::PastBinding => f.write_str("n = past-binding"),
        }
    }
}

/// Parses "1M,16M,500K,1000,past-binding" (decimal suffixes).
pub(crate) fn parse(s: &str) -> CliResult<Vec<Size>> {
    s.split(',')
        .map(|t| {
            let t = t.trim();
            if t == "past-binding" {
                return Ok(Size::PastBinding);
            }
            let (num, mul) = match t.chars().last() {
                Some('k' | 'K') => (&t[..t.len() - 1], 1_000),
                Some('m' | 'M') => (&t[..t.len() - 1], 1_000_000),
                Some('g' | 'G') => (&t[..t.len() - 1], 1_000_000_000),
                _ => (t, 1),
            };
            let v: f64 = num
                .parse()
                .map_err(|_| format!("--n: `{t}` is not a size like 1M, 500K or past-binding"))?;
            if !v.is_finite() || v < 0.0 {
                return Err(format!("--n: `{t}` must be a finite, non-negative number").into());
            }
            let n = v * mul as f64;
            if !(1.0..=4e9).contains(&n) {
                return Err(format!("--n: `{t}` must be between 1 and 4G").into());
            }
            Ok(Size::Items(n as usize))
        })
        .collect()
}

/// The memory available to this process (`MemAvailable` of `/proc/meminfo`), where known.
pub(crate) fn available_memory() -> Option<u64> {
    let text = std::fs::read_to_string("/proc/meminfo").ok()?;
    let line = text.lines().find(|l| l.starts_with("MemAvailable:"))?;
    let kib: u64 = line.split_whitespace().nth(1)?.parse().ok()?;
    kib.checked_mul(1024)
}

/// The largest of 1, 2 and 5 times a power of ten that is at most `n` (at least 1).
fn round_down(n: usize) -> usize {
    let mut best = 1;
    let mut p = 1usize;
    while p <= n {
        for m in [1, 2, 5] {
            if let Some(v) = p.checked_mul(m) {
                if v <= n {
                    best = v;
                }
            }
        }
        match p.checked_mul(10) {
            Some(q) => p = q,
            None => break,
        }
    }
    best
}

impl Scenario {
    /// The fewest items whose largest binding exceeds [`GUARANTEED_BINDING`] (1 for a
    /// scenario that binds nothing per item), in whole groups.
    pub(crate) fn past_binding(&self) -> usize {
        if self.binding_bytes == 0 {
            return 1;
        }
        let n = (GUARANTEED_BINDING / self.binding_bytes + 1) as usize;
        n.next_multiple_of(self.granule.max(1))
    }

    /// Host memory a run at `n` needs.
    pub(crate) fn memory_at(&self, n: usize) -> u64 {
        self.bytes_per_item
            .saturating_mul(n as u64)
            .saturating_add(self.fixed_bytes)
    }

    /// The size it runs for `size` with `available` bytes of memory (where known), and a note
    /// where that is not the size asked for. Below its minimum it fails when `named` (the
    /// scenario was asked for by name) and is skipped (`Ok(None)`) otherwise; past the memory
    /// available it does what `shortfall` says.
    pub(crate) fn resolve(
        &self,
        size: Size,
        named: bool,
        available: Option<u64>,
        shortfall: Shortfall,
    ) -> CliResult<Option<(usize, Option<String>)>> {
        let asked = match size {
            Size::Items(n) => n,
            Size::PastBinding => self.past_binding(),
        };
        if let Some((min, why)) = self.min_n {
            if asked < min {
                if named {
                    return Err(
                        format!("--n {asked}: `{}` needs at least {min} items ({why})", self.name).into(),
                    );
                }
                return Ok(None);
            }
        }
        let mut n = asked;
        let mut notes = Vec::new();
        if let Some((max, why)) = self.max_n {
            if n > max {
                n = max;
                notes.push(format!("at most {max} items: {why}"));
            }
        }
        if let Some(avail) = available {
            if self.memory_at(n) > avail && shortfall == Shortfall::Refuse {
                return Err(format!(
                    "--n {n}: `{}` needs about {:.1} GB of memory, but {:.1} GB is available \
                     (MemAvailable in /proc/meminfo); choose a smaller --n",
                    self.name,
                    self.memory_at(n) as f64 / 1e9,
                    avail as f64 / 1e9
                )
                .into());
            }
            if self.memory_at(n) > avail {
                let fit = (avail.saturating_sub(self.fixed_bytes) / self.bytes_per_item.max(1)) as usize;
                let fit = round_down(fit).max(self.min_n.map_or(1, |m| m.0));
                notes.push(format!(
                    "{n} items need about {:.1} GB of memory, {:.1} GB is available (MemAvailable)",
                    self.memory_at(n) as f64 / 1e9,
                    avail as f64 / 1e9
                ));
                n = fit.min(n);
            }
        }
        let note =
            (n != asked).then(|| format!("{}: n = {asked} runs as {n} ({})", self.name, notes.join("; ")));
        Ok(Some((n, note)))
    }
}

#[cfg(test)]
mod tests {
    use super::super::scenarios::scenario;
    use super::*;

    #[test]
    fn sizes_parse_and_round() {
        assert_eq!(
            parse("1M, 500K,7,past-binding").unwrap(),
            [
                Size::Items(1_000_000),
                Size::Items(500_000),
                Size::Items(7),
                Size::PastBinding
            ]
        );
        for bad in ["12Q", "0", "-1", "5G", "nan"] {
            assert!(parse(bad).is_err(), "{bad}");
        }
        assert_eq!(round_down(16_000_000), 10_000_000);
        assert_eq!(round_down(4_999), 2_000);
        assert_eq!(round_down(0), 1);
    }

    /// The smallest size past one binding of each kind of scenario, and the limits.
    #[test]
    fn each_scenario_runs_past_one_binding_or_at_its_limit() {
        let at = |name: &str, size| {
            scenario(name)
                .unwrap()
                .resolve(size, true, None, Shortfall::Refuse)
                .unwrap()
        };
        assert_eq!(at("affine", Size::PastBinding), Some((11_184_811, None)));
        assert_eq!(at("affine_soa", Size::PastBinding), Some((33_554_433, None)));
        assert_eq!(at("skin", Size::PastBinding), Some((8_388_609, None)));
        assert_eq!(at("sample", Size::PastBinding), Some((8_389_000, None)));
        assert_eq!(at("hierarchy", Size::PastBinding), Some((2_097_200, None)));
        assert_eq!(at("submit", Size::PastBinding), Some((1, None)));
        let (n, note) = at("sequence", Size::PastBinding).unwrap();
        assert_eq!(n, 2_097_152);
        assert!(note.unwrap().contains("binds each result whole"));
        assert!(scenario("sample")
            .unwrap()
            .resolve(Size::Items(999), true, None, Shortfall::Refuse)
            .unwrap_err()
            .to_string()
            .contains("--n"));
        assert_eq!(
            scenario("sample")
                .unwrap()
                .resolve(Size::Items(999), false, None, Shortfall::Refuse)
                .unwrap(),
            None
        );
        let affine = scenario("affine").unwrap();
        let at_16m =
            |shortfall| affine.resolve(Size::Items(16_000_000), true, Some(1_000_000_000), shortfall);
        let (n, note) = at_16m(Shortfall::Lower).unwrap().unwrap();
        assert_eq!(n, 10_000_000);
        assert!(note.unwrap().contains("MemAvailable"));
        let e = at_16m(Shortfall::Refuse).unwrap_err().to_string();
        assert!(
            e.contains("--n 16000000") && e.contains("memory") && e.contains("available"),
            "{e}"
        );
    }
}
