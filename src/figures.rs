//! Numbers as people read them in messages and labels: rounded to the digits that
//! matter, in plain decimals where that is short, with their unit.

/// `x` with at most `digits` decimals, trailing zeros dropped ("2.4", "90", "0.47").
pub fn short(x: f64, digits: usize) -> String {
    let s = format!("{x:.digits$}");
    let s = if s.contains('.') { s.trim_end_matches('0').trim_end_matches('.').to_string() } else { s };
    if s == "-0" {
        "0".into()
    } else {
        s
    }
}

/// `x` to `digits` significant digits, trailing zeros dropped ("2.4", "0.002032").
pub fn significant(x: f64, digits: i32) -> String {
    if !(x.is_finite() && x != 0.0) {
        return short(x, 0);
    }
    let decimals = (digits - 1 - x.abs().log10().floor() as i32).max(0) as usize;
    short(x, decimals)
}

/// `x` to 4 significant digits: plain decimals from 1e-3 to below 1e6 ("0.01386",
/// "2.747", "1035", "28420"), else scientific ("1.035e-6", "2.5e7"); "infinite" and
/// "NaN" spelled out.
pub fn figure(x: f64) -> String {
    if x.is_nan() {
        return "NaN".into();
    }
    if x.is_infinite() {
        return if x > 0.0 { "infinite".into() } else { "-infinite".into() };
    }
    let a = x.abs();
    if a == 0.0 || (1e-3..1e4).contains(&a) {
        // rounding may carry to the next decade (9999.7 → "10000"): still 4 figures' worth
        return significant(x, 4);
    }
    if (1e4..1e6).contains(&a) {
        // whole numbers rounded to 4 figures ("28418.5" → "28420")
        let step = 10f64.powi(a.log10().floor() as i32 - 3);
        return format!("{}", (x / step).round() * step);
    }
    let s = format!("{x:.3e}");
    // trailing zeros of the mantissa dropped: "1.500e-6" → "1.5e-6"
    match s.split_once('e') {
        Some((m, e)) => {
            let m = if m.contains('.') { m.trim_end_matches('0').trim_end_matches('.') } else { m };
            format!("{m}e{e}")
        }
        None => s,
    }
}

/// A length with its unit ("0.01386 mm"); a unitless model's in "units"; bare
/// when `unit` is empty (a ratio).
pub fn length(x: f64, unit: &str) -> String {
    match unit {
        "" => figure(x),
        "unitless" => format!("{} units", figure(x)),
        u => format!("{} {u}", figure(x)),
    }
}

/// A point with its unit ("(12.5, -3, 0.25) mm"; a unitless model's bare).
pub fn point(p: [f64; 3], unit: &str) -> String {
    let inner = p.map(figure).join(", ");
    if unit.is_empty() || unit == "unitless" {
        format!("({inner})")
    } else {
        format!("({inner}) {unit}")
    }
}

/// `v` rounded to 4 significant digits (`120.0`, `12.35`, `0.1235`; whole numbers
/// from 1000 up: `1235`, `12346`), the way a drawing's dimensions read.
pub fn dimension(v: f64) -> String {
    if !v.is_finite() {
        return format!("{v}");
    }
    if v == 0.0 {
        return "0".to_string();
    }
    let mag = v.abs().log10().floor() as i32;
    let decimals = (3 - mag).clamp(0, 15) as usize;
    format!("{v:.decimals$}")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn dimensions_keep_four_figures() {
        assert_eq!(dimension(120.0), "120.0");
        assert_eq!(dimension(12.3456), "12.35");
        assert_eq!(dimension(0.123456), "0.1235");
        assert_eq!(dimension(1234.4), "1234");
        assert_eq!(dimension(123456.0), "123456");
    }

    #[test]
    fn figures_have_four_significant_digits_at_most() {
        assert_eq!(figure(0.0003046548099427039), "3.047e-4");
        assert_eq!(figure(0.013862), "0.01386");
        assert_eq!(figure(2.7469), "2.747");
        assert_eq!(figure(1035.2), "1035");
        assert_eq!(figure(99999.9), "100000");
        assert_eq!(figure(28418.5), "28420");
        assert_eq!(figure(2.5e7), "2.5e7");
        assert_eq!(figure(1.5e-6), "1.5e-6");
        assert_eq!(figure(-0.5), "-0.5");
        assert_eq!(figure(0.0), "0");
        assert_eq!(figure(f64::INFINITY), "infinite");
        assert_eq!(length(0.2, "mm"), "0.2 mm");
        assert_eq!(length(0.2, "unitless"), "0.2 units");
        assert_eq!(length(0.2, ""), "0.2");
        assert_eq!(point([12.5, -3.0, 0.25], "in"), "(12.5, -3, 0.25) in");
        // never more than 4 significant digits, whatever the value
        for k in -12..12 {
            for m in [1.0, 1.23456789, 9.99999, 5.5] {
                let s = figure(m * 10f64.powi(k));
                let digits: String = s.split('e').next().unwrap_or("").chars().filter(|c| c.is_ascii_digit()).collect();
                let sig = digits.trim_start_matches('0').trim_end_matches('0');
                assert!(sig.len() <= 4 || s.ends_with("00000"), "{s}");
            }
        }
    }
}
