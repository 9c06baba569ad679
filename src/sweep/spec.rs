//! `--vary NAME=SPEC`: the values one param takes in a sweep.
//!
//! SPEC is a list `0.5,1,2`, a linear range `START:STOP:COUNT` (`0.1:1:10`: ten values from
//! 0.1 to 1, both ends included) or a logarithmic range `log:START:STOP:COUNT` (`log:1e-3:1:7`:
//! seven values evenly spaced in log10). Ranges rise (START < STOP) and have at least two
//! points; computed range values are rounded to 12 significant digits, so `0:1:11` gives 0.3
//! and not 0.30000000000000004.

/// The most runs one sweep plans: far beyond what a cluster's job array takes, and a typo in a
/// COUNT rather than a plan.
pub const MAX_RUNS: usize = 1_000_000;

/// One `--vary`: the param and its values, in order.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Vary {
    pub name: String,
    /// The SPEC as written, for the manifest and messages.
    pub spec: String,
    pub values: Vec<f64>,
}

/// A bad `--vary`: what is wrong and what to write instead.
#[derive(Debug, Clone, PartialEq)]
pub struct SpecError {
    pub message: String,
    pub help: String,
}

impl std::fmt::Display for SpecError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}\n  help: {}", self.message, self.help)
    }
}

const FORMS: &str = "write NAME=a,b,c (a list), NAME=START:STOP:COUNT (a linear range, e.g. k=0.1:1:10) or NAME=log:START:STOP:COUNT (a logarithmic range, e.g. k=log:1e-3:1:7)";

/// Parses `NAME=SPEC`.
pub fn parse(arg: &str) -> Result<Vary, SpecError> {
    let fail = |message: String, help: &str| SpecError {
        message: format!("--vary {arg}: {message}"),
        help: help.to_string(),
    };
    let Some((name, spec)) = arg.split_once('=') else {
        return Err(fail("is not NAME=SPEC".into(), FORMS));
    };
    let (name, spec) = (name.trim(), spec.trim());
    if name.is_empty() {
        return Err(fail("has no param name before `=`".into(), FORMS));
    }
    if spec.is_empty() {
        return Err(fail(format!("gives `{name}` no values"), FORMS));
    }
    let values = if let Some(range) = spec.strip_prefix("log:") {
        range_values(name, range, true).map_err(|(m, h)| fail(m, &h))?
    } else if spec.contains(':') {
        range_values(name, spec, false).map_err(|(m, h)| fail(m, &h))?
    } else {
        list_values(spec).map_err(|(m, h)| fail(m, &h))?
    };
    Ok(Vary {
        name: name.to_string(),
        spec: spec.to_string(),
        values,
    })
}

fn number(s: &str, what: &str) -> Result<f64, (String, String)> {
    let s = s.trim();
    if s.is_empty() {
        return Err((
            format!("the {what} is missing"),
            "every value must be a number, e.g. 0.5, 2 or 1e-3".into(),
        ));
    }
    match s.parse::<f64>() {
        Ok(v) if v.is_finite() => Ok(v),
        _ => Err((
            format!("`{s}` ({what}) is not a finite number"),
            "every value must be a number, e.g. 0.5, 2 or 1e-3".into(),
        )),
    }
}

fn list_values(spec: &str) -> Result<Vec<f64>, (String, String)> {
    let mut values: Vec<f64> = Vec::new();
    // The bits seen so far (0 and -0 as one), so that a long list is not quadratic.
    let mut seen = std::collections::HashSet::new();
    for (i, item) in spec.split(',').enumerate() {
        let v = number(item, &format!("value {} of the list", i + 1))?;
        if !seen.insert((v + 0.0).to_bits()) {
            return Err((
                format!("lists {} twice", item.trim()),
                "list each value once; --replicates N repeats every point with other seeds".into(),
            ));
        }
        values.push(v);
    }
    Ok(values)
}

fn range_values(name: &str, spec: &str, log: bool) -> Result<Vec<f64>, (String, String)> {
    let form = if log {
        "log:START:STOP:COUNT, e.g. k=log:1e-3:1:7"
    } else {
        "START:STOP:COUNT, e.g. k=0.1:1:10"
    };
    let parts: Vec<&str> = spec.split(':').collect();
    if parts.len() != 3 {
        return Err((
            format!(
                "a {} range has three parts, this one has {}",
                if log { "logarithmic" } else { "linear" },
                parts.len()
            ),
            format!("write {form}"),
        ));
    }
    let start = number(parts[0], "START")?;
    let stop = number(parts[1], "STOP")?;
    let count_text = parts[2].trim();
    // Read as a number so that `1e3` counts too; checked before anything is allocated.
    let count = match count_text.parse::<f64>() {
        Ok(n) if n.is_finite() && n.fract() == 0.0 => n,
        _ => {
            return Err((
                format!("the COUNT `{count_text}` is not a whole number"),
                format!("the last part is how many values, e.g. 10 or 1e3: {form}"),
            ));
        }
    };
    if count < 2.0 {
        return Err((
            format!(
                "a range of {count} value{} is not a range",
                if count == 1.0 { "" } else { "s" }
            ),
            "give COUNT >= 2, or write a single value as a list: k=0.5".into(),
        ));
    }
    if count > MAX_RUNS as f64 {
        return Err((
            format!("the COUNT {count_text} is more than the {MAX_RUNS} runs one sweep plans"),
            "use fewer values, or several sweeps".into(),
        ));
    }
    let count = count as usize;
    if stop <= start {
        let prefix = if log { "log:" } else { "" };
        let mut help = if stop == start {
            format!(
                "ranges rise: START:STOP:COUNT with START < STOP; for the one value write {name}={start}"
            )
        } else {
            format!(
                "ranges rise: START:STOP:COUNT with START < STOP, e.g. {name}={prefix}{}:{}:{count}",
                parts[1].trim(),
                parts[0].trim()
            )
        };
        if stop < start && (!log || stop > 0.0) && count <= 10 {
            // The same values falling, as a list (a list takes any order).
            if let Ok(mut v) = range_values(name, &format!("{stop}:{start}:{count}"), log) {
                v.reverse();
                let list: Vec<String> = v.iter().map(|x| x.to_string()).collect();
                help.push_str(&format!(
                    "; or list them in the order you want: {name}={}",
                    list.join(",")
                ));
            }
        }
        return Err((
            format!("the range does not rise: STOP {stop} is not above START {start}"),
            help,
        ));
    }
    if log && start <= 0.0 {
        return Err((
            format!("a logarithmic range needs positive ends, START is {start}"),
            "use START > 0, e.g. log:1e-3:1:7, or a linear range START:STOP:COUNT".into(),
        ));
    }
    let last = (count - 1) as f64;
    let values: Vec<f64> = (0..count)
        .map(|i| {
            if i == 0 {
                return start;
            }
            if i == count - 1 {
                return stop;
            }
            let f = i as f64 / last;
            let v = if log {
                10f64.powf(start.log10() + f * (stop.log10() - start.log10()))
            } else {
                start + f * (stop - start)
            };
            round12(v)
        })
        .collect();
    if values.windows(2).any(|w| w[0] >= w[1]) {
        return Err((
            format!("{count} values between {start} and {stop} do not all differ at 12 digits"),
            "use fewer values or a wider range".into(),
        ));
    }
    Ok(values)
}

/// Rounds to 12 significant digits: range values read as the decimals one would type.
fn round12(v: f64) -> f64 {
    format!("{v:.11e}").parse().unwrap_or(v)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn values(arg: &str) -> Vec<f64> {
        parse(arg).unwrap_or_else(|e| panic!("{arg}: {e}")).values
    }

    fn error(arg: &str) -> String {
        match parse(arg) {
            Ok(v) => panic!("{arg} was accepted: {v:?}"),
            Err(e) => e.to_string(),
        }
    }

    #[test]
    fn lists_keep_their_order() {
        assert_eq!(values("k=0.5,1,2"), [0.5, 1.0, 2.0]);
        assert_eq!(values("k = 2, 1e-3 ,-1"), [2.0, 1e-3, -1.0]);
        assert_eq!(values("k=7"), [7.0]);
    }

    #[test]
    fn linear_ranges_include_both_ends_and_read_as_typed() {
        let v = values("k=0.1:1:10");
        assert_eq!(v, [0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9, 1.0]);
        assert_eq!(values("k=0:1:11")[3], 0.3);
        assert_eq!(values("k=-1:1:3"), [-1.0, 0.0, 1.0]);
    }

    #[test]
    fn log_ranges_are_even_in_log10() {
        let v = values("k=log:1e-3:1:7");
        assert_eq!(v.len(), 7);
        assert_eq!(v[0], 1e-3);
        assert_eq!(v[2], 1e-2);
        assert_eq!(v[4], 1e-1);
        assert_eq!(v[6], 1.0);
        assert_eq!(v[1], 0.00316227766017);
    }

    #[test]
    fn bad_specs_say_what_is_wrong() {
        assert!(
            error("k=1:0:3").contains("does not rise"),
            "{}",
            error("k=1:0:3")
        );
        assert!(error("k=1:0:3").contains("help:"));
        assert!(error("k=").contains("no values"));
        assert!(error("k=1,,2").contains("value 2 of the list is missing"));
        assert!(error("k").contains("NAME=SPEC"));
        assert!(error("=1,2").contains("no param name"));
        assert!(error("k=1,x").contains("`x`"));
        assert!(error("k=1,1").contains("twice"));
        assert!(error("k=0:1").contains("three parts"));
        assert!(error("k=0:1:2.5").contains("whole number"));
        assert!(error("k=0:1:1").contains("not a range"));
        assert!(error("k=log:0:1:3").contains("positive"));
        assert!(error("k=log:1:0.1:3").contains("does not rise"));
        assert!(error("k=0:1:inf").contains("whole number"));
        assert!(error("k=nan,1").contains("finite"));
    }
}
