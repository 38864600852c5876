//! Stage: STEP text primitives. Takes plain values (labels, seconds, reals, ids,
//! knot vectors) and returns the text STEP writes for them: the file header, string
//! literals, reals with round-trip precision, lists, logicals, and knot vectors as
//! distinct knots with multiplicities. No state, no records.
use super::FILE_SCHEMA;
use std::fmt::Write as _;

// ---------------------------------------------------------------------------
// header and small text helpers

pub(super) fn header(file_label: &str, unix_seconds: i64) -> String {
    let version = env!("CARGO_PKG_VERSION");
    format!(
        "HEADER;\nFILE_DESCRIPTION(('torse developable surface model'),'2;1');\n\
FILE_NAME('{name}','{time}',('torse'),('torse'),'torse {version}','torse','');\n\
FILE_SCHEMA(('{FILE_SCHEMA}'));\nENDSEC;\n",
        name = step_escape(file_label),
        time = iso8601_utc(unix_seconds),
    )
}

pub(super) fn timestamp_seconds() -> i64 {
    if let Some(s) = std::env::var("SOURCE_DATE_EPOCH").ok().and_then(|v| v.trim().parse::<i64>().ok()) {
        return s;
    }
    std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH).map(|d| i64::try_from(d.as_secs()).unwrap_or(0)).unwrap_or(0)
}

/// `YYYY-MM-DDTHH:MM:SSZ` for seconds since 1970-01-01 UTC (proleptic Gregorian).
pub(super) fn iso8601_utc(secs: i64) -> String {
    let days = secs.div_euclid(86_400);
    let rem = secs.rem_euclid(86_400);
    // civil-from-days (H. Hinnant)
    let z = days + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z.rem_euclid(146_097);
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let day = doy - (153 * mp + 2) / 5 + 1;
    let month = if mp < 10 { mp + 3 } else { mp - 9 };
    let year = yoe + era * 400 + i64::from(month <= 2);
    format!("{year:04}-{month:02}-{day:02}T{:02}:{:02}:{:02}Z", rem / 3600, rem / 60 % 60, rem % 60)
}

/// A STEP string literal body: `'` doubled, `\` doubled, non-ASCII and control
/// characters as `\X2\…\X0\` (UTF-16 code units).
pub(super) fn step_escape(s: &str) -> String {
    let mut out = String::with_capacity(s.len());
    let mut wide: Vec<u16> = Vec::new();
    let flush = |wide: &mut Vec<u16>, out: &mut String| {
        if !wide.is_empty() {
            out.push_str("\\X2\\");
            for u in wide.iter() {
                let _ = write!(out, "{u:04X}");
            }
            out.push_str("\\X0\\");
            wide.clear();
        }
    };
    for c in s.chars() {
        if c.is_ascii() && !c.is_ascii_control() {
            flush(&mut wide, &mut out);
            match c {
                '\'' => out.push_str("''"),
                '\\' => out.push_str("\\\\"),
                _ => out.push(c),
            }
        } else {
            let mut buf = [0u16; 2];
            wide.extend_from_slice(c.encode_utf16(&mut buf));
        }
    }
    flush(&mut wide, &mut out);
    out
}

/// A STEP real with round-trip precision (`1.0`, `0.1`, `1.0E-7`, `-2.5E20`).
pub(super) fn real(x: f64) -> String {
    if x == 0.0 {
        return "0.0".into();
    }
    let s = format!("{x:?}");
    match s.split_once('e') {
        Some((m, e)) if m.contains('.') => format!("{m}E{e}"),
        Some((m, e)) => format!("{m}.0E{e}"),
        None => s,
    }
}

pub(super) fn reals(xs: &[f64]) -> String {
    let v: Vec<String> = xs.iter().map(|&x| real(x)).collect();
    format!("({})", v.join(", "))
}

pub(super) fn refs(ids: impl IntoIterator<Item = usize>) -> String {
    let v: Vec<String> = ids.into_iter().map(|i| format!("#{i}")).collect();
    format!("({})", v.join(", "))
}

pub(super) fn ints(xs: &[usize]) -> String {
    let v: Vec<String> = xs.iter().map(|x| x.to_string()).collect();
    format!("({})", v.join(", "))
}

pub(super) fn logical(b: Option<bool>) -> &'static str {
    match b {
        Some(true) => ".T.",
        Some(false) => ".F.",
        None => ".U.",
    }
}

/// Distinct knots and multiplicities, exact comparison (no tolerance merging).
pub(super) fn knots_mults(knots: &[f64]) -> (Vec<f64>, Vec<usize>) {
    let mut k: Vec<f64> = Vec::new();
    let mut m: Vec<usize> = Vec::new();
    for &x in knots {
        match k.last() {
            Some(&last) if last == x => {
                if let Some(c) = m.last_mut() {
                    *c += 1;
                }
            }
            _ => {
                k.push(x);
                m.push(1);
            }
        }
    }
    (k, m)
}
