//! The memory budget, `--max-memory`: parsed from the flag or 80 % of the machine's
//! physical memory, and the messages that name it when an estimate exceeds it.

use std::sync::OnceLock;

use crate::failure::{Failure, usage};

/// The budget in force and how the user would change it.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct MemoryBudget {
    /// Bytes.
    pub bytes: u64,
    /// What it is set to, for messages: `200M`, or `the default, 80 % of 25.3 GB`.
    pub now: String,
}

static BUDGET: OnceLock<Option<MemoryBudget>> = OnceLock::new();

/// Share of physical memory the default budget allows.
const DEFAULT_SHARE: f64 = 0.8;

/// Sets the budget from `--max-memory` (or the default); called once, before any command.
pub fn configure(flag: Option<&str>) -> Result<(), Failure> {
    let budget = match flag {
        Some(text) => Some(MemoryBudget {
            bytes: parse_size(text).map_err(|e| usage(format!("--max-memory {e}")))?,
            now: text.to_string(),
        }),
        None => physical_memory().map(|total| MemoryBudget {
            bytes: (total as f64 * DEFAULT_SHARE) as u64,
            now: format!("the default, 80 % of {}", jnd_image::human_bytes(total)),
        }),
    };
    let _ = BUDGET.set(budget);
    Ok(())
}

/// The budget, `None` when neither the flag nor the machine says one.
pub fn budget() -> Option<&'static MemoryBudget> {
    BUDGET.get().and_then(Option::as_ref)
}

/// The budget in bytes, `None` for no limit.
pub fn budget_bytes() -> Option<u64> {
    budget().map(|b| b.bytes)
}

/// `raise --max-memory (now …) or …`: the end of a message refusing a run over budget.
pub fn hint(otherwise: &str) -> String {
    let now = budget().map_or_else(|| "unset".to_string(), |b| b.now.clone());
    format!("raise --max-memory (now {now}) or {otherwise}")
}

/// Physical memory (bytes): `MemTotal` of `/proc/meminfo`.
fn physical_memory() -> Option<u64> {
    let text = std::fs::read_to_string("/proc/meminfo").ok()?;
    let line = text.lines().find(|l| l.starts_with("MemTotal:"))?;
    let kib: u64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kib * 1024)
}

/// Parses `--max-memory`: bytes, or a number with `K`, `M`, `G` or `T` (powers of 1024,
/// as `sort -S` and container limits read them; `KiB`, `MB`… also accepted as the same).
pub fn parse_size(text: &str) -> Result<u64, String> {
    let t = text.trim();
    let split = t.find(|c: char| c.is_ascii_alphabetic()).unwrap_or(t.len());
    let (number, unit) = t.split_at(split);
    let value: f64 = number
        .trim()
        .parse()
        .map_err(|_| format!("{text:?} is not a size: give bytes or a number with K, M, G or T"))?;
    let scale = match unit.trim().to_ascii_uppercase().trim_end_matches('B').trim_end_matches('I') {
        "" => 1u64,
        "K" => 1 << 10,
        "M" => 1 << 20,
        "G" => 1 << 30,
        "T" => 1 << 40,
        _ => return Err(format!("{text:?}: the unit must be K, M, G or T")),
    };
    let bytes = value * scale as f64;
    if !(bytes.is_finite() && bytes >= 1.0 && bytes < 2f64.powi(63)) {
        return Err(format!("{text:?}: the budget must be at least one byte"));
    }
    Ok(bytes as u64)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sizes_read_as_memory_limits_are_written() {
        assert_eq!(parse_size("200M"), Ok(200 << 20));
        assert_eq!(parse_size("1.5G"), Ok(3 << 29));
        assert_eq!(parse_size("8GiB"), Ok(8 << 30));
        assert_eq!(parse_size("4096"), Ok(4096));
        assert!(parse_size("0").is_err());
        assert!(parse_size("12X").is_err());
        assert!(parse_size("lots").is_err());
    }
}
