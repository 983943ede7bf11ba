//! Numbers as text for files and messages (`docs/design.md`, "Fabrication
//! outputs").
//!
//! In: a coordinate and a number of significant digits. Out: its shortest
//! decimal form that reads back to the rounded value — 17 digits read back
//! bit-exactly (OBJ output of `register`), 9 are the OBJ writer's default,
//! 6 suit messages. Shared by the OBJ writer, the panel layout's messages
//! and the CLI, so it belongs to none of them.

/// `x` with `digits` significant digits, in the shortest form that reads
/// back to the rounded value (like C's `%.9g` without padding zeros).
pub fn fmt_sig(x: f64, digits: usize) -> String {
    // 17 significant digits identify every f64, so rounding to them reads
    // back to `x` itself: skip the (slow, exact-mode) round trip.
    let r = if digits >= 17 {
        x
    } else {
        round_sig(x, digits)
    };
    Sig(r).to_string()
}

/// `x` rounded to `digits` significant digits.
pub fn round_sig(x: f64, digits: usize) -> f64 {
    format!("{:.*e}", digits.saturating_sub(1), x)
        .parse()
        .unwrap_or(x)
}

/// A space and `fmt_sig(x, 17)`, written to `w` without a `String`.
pub fn write_sig17(w: &mut dyn std::io::Write, x: f64) -> std::io::Result<()> {
    write!(w, " {}", Sig(x))
}

/// The one rule for how a (rounded) number is written: `0`, plain digits
/// between 1e-5 and 1e15, exponent form beyond.
struct Sig(f64);

impl std::fmt::Display for Sig {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let r = self.0;
        if r == 0.0 {
            f.write_str("0")
        } else if (1e-5..1e15).contains(&r.abs()) {
            std::fmt::Display::fmt(&r, f)
        } else {
            std::fmt::LowerExp::fmt(&r, f)
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn significant_digits() {
        assert_eq!(fmt_sig(0.0, 9), "0");
        assert_eq!(fmt_sig(1.0, 9), "1");
        assert_eq!(fmt_sig(-12.3456789012, 9), "-12.3456789");
        assert_eq!(fmt_sig(1.0 / 3.0, 9), "0.333333333");
        assert_eq!(fmt_sig(3.2e-15, 9), "3.2e-15");
        assert_eq!(fmt_sig(0.1 + 0.2, 17), "0.30000000000000004");
        assert_eq!(fmt_sig(-1.5e-300, 17), "-1.5e-300");
    }

    /// The 17-digit shortcut equals the round trip it skips.
    #[test]
    fn seventeen_digits_read_back_exactly() {
        let mut bits = 0x9e37_79b9_7f4a_7c15u64;
        for _ in 0..20_000 {
            bits ^= bits << 13;
            bits ^= bits >> 7;
            bits ^= bits << 17;
            let x = f64::from_bits(bits);
            if !x.is_finite() {
                continue;
            }
            let r: f64 = format!("{:.16e}", x).parse().unwrap();
            assert_eq!(r.to_bits(), x.to_bits(), "{x:e}");
        }
    }

    /// `write_sig17` writes the bytes of `fmt_sig(x, 17)` after a space.
    #[test]
    fn write_sig17_matches_fmt_sig() {
        let mut bits = 0x2545_f491_4f6c_dd1du64;
        let mut xs = vec![
            0.0,
            -0.0,
            1.0,
            -1e-5,
            1e15,
            9.99e14,
            1e-300,
            f64::NAN,
            f64::INFINITY,
        ];
        for _ in 0..20_000 {
            bits ^= bits << 13;
            bits ^= bits >> 7;
            bits ^= bits << 17;
            xs.push(f64::from_bits(bits));
            xs.push((bits >> 11) as f64 / (1u64 << 40) as f64 - 2048.0);
        }
        for x in xs {
            let mut out = Vec::new();
            write_sig17(&mut out, x).unwrap();
            assert_eq!(
                String::from_utf8(out).unwrap(),
                format!(" {}", fmt_sig(x, 17)),
                "{x:e}"
            );
        }
    }
}
