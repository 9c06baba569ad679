//! Whether a run fits in memory, asked before it allocates: the memory it needs at the start
//! against what the machine and the process may give it (`MemAvailable`, the address-space
//! and data limits of `ulimit -v` / `-d`, and `--max-memory`), and a fallible reservation
//! before the big allocations, so that a failure is an error and not an abort.

/// A size in B, KiB, MiB, GiB or TiB, one decimal.
pub fn bytes(b: u64) -> String {
    const UNITS: [&str; 5] = ["B", "KiB", "MiB", "GiB", "TiB"];
    let mut v = b as f64;
    let mut u = 0;
    while v >= 1024.0 && u + 1 < UNITS.len() {
        v /= 1024.0;
        u += 1;
    }
    if u == 0 {
        format!("{b} B")
    } else {
        format!("{v:.1} {}", UNITS[u])
    }
}

/// What a run needs at the start, by part, in bytes.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Need {
    pub grid: u64,
    pub tissue: u64,
}

impl Need {
    pub fn total(&self) -> u64 {
        self.grid.saturating_add(self.tissue)
    }
}

/// The most a run may use, and where that bound comes from.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Available {
    pub bytes: u64,
    pub source: Source,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Source {
    /// `MemAvailable` in /proc/meminfo.
    Machine,
    /// What is left under the address-space limit (`ulimit -v`).
    AddressSpace,
    /// What is left under the data limit (`ulimit -d`).
    Data,
    /// `--max-memory`.
    Asked,
}

impl Source {
    pub fn words(self) -> &'static str {
        match self {
            Source::Machine => "memory available on this machine (MemAvailable)",
            Source::AddressSpace => "address space left under this process's limit (ulimit -v)",
            Source::Data => "data size left under this process's limit (ulimit -d)",
            Source::Asked => "--max-memory allows",
        }
    }
}

#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum MemoryError {
    #[error(
        "this run needs about {} at the start (grid {}, tissue {}), more than the {} {}",
        bytes(need.total()),
        bytes(need.grid),
        bytes(need.tissue),
        bytes(available.bytes),
        available.source.words()
    )]
    TooLarge { need: Need, available: Available },
    /// A reservation that failed although the estimate fit.
    #[error("cannot allocate {} for {what}: out of memory", bytes(*size))]
    Alloc { size: u64, what: &'static str },
}

/// The tightest bound on what this process may allocate, if any is known.
pub fn available(asked: Option<u64>) -> Option<Available> {
    let status = std::fs::read_to_string("/proc/self/status").unwrap_or_default();
    let limits = std::fs::read_to_string("/proc/self/limits").unwrap_or_default();
    let meminfo = std::fs::read_to_string("/proc/meminfo").unwrap_or_default();
    let kib = |text: &str, key: &str| -> Option<u64> {
        let line = text.lines().find(|l| l.starts_with(key))?;
        let n: u64 = line[key.len()..]
            .trim()
            .trim_end_matches("kB")
            .trim()
            .parse()
            .ok()?;
        Some(n.saturating_mul(1024))
    };
    let limit = |name: &str| -> Option<u64> {
        let line = limits.lines().find(|l| l.starts_with(name))?;
        line[name.len()..].split_whitespace().next()?.parse().ok()
    };
    let left =
        |lim: Option<u64>, used: Option<u64>| lim.map(|l| l.saturating_sub(used.unwrap_or(0)));
    [
        (kib(&meminfo, "MemAvailable:"), Source::Machine),
        (
            left(limit("Max address space"), kib(&status, "VmSize:")),
            Source::AddressSpace,
        ),
        (
            left(limit("Max data size"), kib(&status, "VmData:")),
            Source::Data,
        ),
        (asked, Source::Asked),
    ]
    .into_iter()
    .filter_map(|(b, source)| b.map(|bytes| Available { bytes, source }))
    .min_by_key(|a| a.bytes)
}

/// `Ok` if `need` fits in `available`.
pub fn check(need: Need, available: Option<Available>) -> Result<(), MemoryError> {
    match available {
        Some(a) if need.total() > a.bytes => Err(MemoryError::TooLarge { need, available: a }),
        _ => Ok(()),
    }
}

/// Reserves `size` bytes and gives them back: an allocation of that size that cannot be
/// had now is an error instead of an abort when it is made for real right after.
pub fn reserve(size: u64, what: &'static str) -> Result<(), MemoryError> {
    let err = MemoryError::Alloc { size, what };
    let n = usize::try_from(size).map_err(|_| err.clone())?;
    let mut probe: Vec<u8> = Vec::new();
    probe.try_reserve_exact(n).map_err(|_| err)?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_run_larger_than_allowed_is_refused_with_the_bound() {
        let need = Need {
            grid: 3 << 30,
            tissue: 1 << 20,
        };
        let a = Available {
            bytes: 1 << 30,
            source: Source::Asked,
        };
        let e = check(need, Some(a)).unwrap_err().to_string();
        assert!(e.contains("3.0 GiB") && e.contains("--max-memory"), "{e}");
        assert!(check(need, None).is_ok());
        assert!(available(Some(1000)).is_some_and(|a| a.bytes <= 1000));
    }

    #[test]
    fn an_impossible_reservation_is_an_error() {
        let e = reserve(u64::MAX / 2, "the grid").unwrap_err().to_string();
        assert!(
            e.contains("cannot allocate") && e.contains("the grid"),
            "{e}"
        );
        reserve(1 << 20, "a little").unwrap();
    }
}
