//! Floats in CSV text, fast: exactly the bytes of Rust's `{}` for `f64`.
//!
//! `{}` prints the shortest decimal digits that read back to the same float
//! (the shortest round trip), laid out without an exponent: `1`, `0.1`,
//! `1000000000000000000000`, `0.0000001`, `-0`, `NaN`, `inf`, `-inf`. Its
//! digit search (Grisu with a Dragon fallback) and its formatting machinery
//! were 10 % of a fiber bundle run (docs/performance.md). [`push_f64`] takes
//! the same shortest digits from `zmij` (a Schubfach-type shortest formatter,
//! whose output is shortest and closest like `{}`'s) and lays them out as `{}`
//! does: the CSV files stay byte for byte what `{}` wrote. The tests compare
//! the two on edge cases (zeros, subnormals, powers of ten, integers, the
//! extremes) and on 10⁶ random floats. [`push_u64`] does the same for the
//! CSV's integers, without `write!`'s formatting machinery. Both append to a
//! byte buffer (ASCII only, so no UTF-8 check per number); a float that is
//! an integer below 2⁵³ in magnitude (a tick's time under the quasi-static
//! drive) is printed as that integer, which is what `{}` prints for it, and
//! zmij's text is taken as it is when it has no exponent and the float is
//! not an integer (the CSV's loads and fractions).

/// Append `x` to `out` exactly as `write!(out, "{x}")` would.
pub fn push_f64(out: &mut Vec<u8>, x: f64) {
    if !x.is_finite() {
        out.extend_from_slice(if x.is_nan() {
            b"NaN"
        } else if x > 0.0 {
            b"inf"
        } else {
            b"-inf"
        });
        return;
    }
    // An integer below 2⁵³: the floats around it are at most 1 apart, so
    // the only shortest digits that read back to it are its own, laid out
    // as that integer (`-0` for −0).
    const EXACT: f64 = (1u64 << 53) as f64;
    let integral = x.trunc() == x;
    if integral && x.abs() < EXACT {
        if x.is_sign_negative() {
            out.push(b'-');
        }
        push_u64(out, x.abs() as u64);
        return;
    }
    if tie_possible(x) {
        // The exact value lies halfway between two shortest candidates:
        // `{}` takes the upper one, zmij the even one. Rare (a float with at
        // most 18 significant digits, the last a 5); `{}` itself decides.
        use std::io::Write as _;
        let _ = write!(out, "{x}");
        return;
    }
    let mut buffer = zmij::Buffer::new();
    let text = buffer.format_finite(x);
    // `text` is [-]d[.ddd][e±x]: the significant digits d₁d₂…dₙ and the
    // position of the point after them, value = ±0.d₁d₂…dₙ × 10^point.
    let text = text.as_bytes();
    // Without an exponent (within its last 5 bytes, `e-324` at the longest)
    // zmij's text of a float that is not an integer is `{}`'s: the same
    // shortest digits, the same sign and point, no trailing zero.
    if !integral && !text[text.len().saturating_sub(5)..].contains(&b'e') {
        out.extend_from_slice(text);
        return;
    }
    let negative = text.first() == Some(&b'-');
    let mut digits = [0u8; 40];
    let mut n = 0;
    let mut point = 0i32;
    let mut seen_point = false;
    let mut k = usize::from(negative);
    while k < text.len() {
        match text[k] {
            b'.' => seen_point = true,
            b'e' => {
                point += parse_exponent(&text[k + 1..]);
                break;
            }
            b => {
                if !seen_point {
                    point += 1;
                }
                if n == 0 && b == b'0' {
                    point -= 1; // a leading zero
                } else if n < digits.len() {
                    digits[n] = b;
                    n += 1;
                }
            }
        }
        k += 1;
    }
    while n > 0 && digits[n - 1] == b'0' {
        n -= 1;
    }
    if negative {
        out.push(b'-');
    }
    let digits = &digits[..n];
    if n == 0 {
        out.push(b'0');
    } else if point <= 0 {
        out.extend_from_slice(b"0.");
        push_zeros(out, -point as usize);
        out.extend_from_slice(digits);
    } else if point as usize >= n {
        out.extend_from_slice(digits);
        push_zeros(out, point as usize - n);
    } else {
        out.extend_from_slice(&digits[..point as usize]);
        out.push(b'.');
        out.extend_from_slice(&digits[point as usize..]);
    }
}

/// The two-digit groups 00, 01, …, 99.
const PAIRS: &[u8; 200] = b"0001020304050607080910111213141516171819\
2021222324252627282930313233343536373839\
4041424344454647484950515253545556575859\
6061626364656667686970717273747576777879\
8081828384858687888990919293949596979899";

/// Append `v` to `out` exactly as `write!(out, "{v}")` would.
pub fn push_u64(out: &mut Vec<u8>, mut v: u64) {
    let mut digits = [0u8; 20];
    let mut at = digits.len();
    while v >= 100 {
        let pair = (v % 100) as usize * 2;
        v /= 100;
        at -= 2;
        digits[at..at + 2].copy_from_slice(&PAIRS[pair..pair + 2]);
    }
    if v >= 10 {
        let pair = v as usize * 2;
        at -= 2;
        digits[at..at + 2].copy_from_slice(&PAIRS[pair..pair + 2]);
    } else {
        at -= 1;
        digits[at] = b'0' + v as u8;
    }
    out.extend_from_slice(&digits[at..]);
}

/// True when the exact decimal expansion of `x` (finite) may end in a 5
/// right after at most 17 significant digits: the only case in which two
/// shortest round-trip candidates are equally close to `x`. Exact for
/// expansions of at most 19 significant digits; a float with more cannot tie
/// with at most 17, except for an integer whose significand is a multiple of
/// 5²⁰ (then true, to be safe).
fn tie_possible(x: f64) -> bool {
    let bits = x.to_bits();
    let exponent = ((bits >> 52) & 0x7ff) as i32;
    let fraction = bits & ((1 << 52) - 1);
    // x = m · 2^q.
    let (mut m, mut q) = if exponent == 0 {
        (fraction, -1074)
    } else {
        (fraction | 1 << 52, exponent - 1075)
    };
    if m == 0 {
        return false;
    }
    let zeros = m.trailing_zeros();
    m >>= zeros;
    q += zeros as i32;
    const LIMIT: u128 = 10_000_000_000_000_000_000; // 10¹⁹
    let significant = if q >= 0 {
        if 64 - m.leading_zeros() + q as u32 > 127 {
            // Over 38 digits, of which at most v₅(m) trailing zeros.
            let mut fives = 0;
            while m.is_multiple_of(5) {
                m /= 5;
                fives += 1;
            }
            return fives >= 20;
        }
        let mut v = u128::from(m) << q;
        while v.is_multiple_of(10) {
            v /= 10;
        }
        v
    } else {
        // x = m · 5^k / 10^k with m · 5^k odd: k decimals, the last not 0.
        let k = -q as u32;
        if k > 27 {
            return false;
        }
        u128::from(m) * 5u128.pow(k)
    };
    significant < LIMIT && significant % 10 == 5 && significant >= 10
}

/// The decimal exponent after zmij's `e`: `+21`, `-7`.
fn parse_exponent(text: &[u8]) -> i32 {
    let (sign, digits) = match text.first() {
        Some(b'-') => (-1, &text[1..]),
        Some(b'+') => (1, &text[1..]),
        _ => (1, text),
    };
    sign * digits
        .iter()
        .fold(0i32, |e, &d| e * 10 + i32::from(d.wrapping_sub(b'0')))
}

fn push_zeros(out: &mut Vec<u8>, count: usize) {
    out.resize(out.len() + count, b'0');
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::RngExt;

    fn check(x: f64) {
        let mut fast = Vec::new();
        push_f64(&mut fast, x);
        assert_eq!(
            String::from_utf8(fast).unwrap(),
            format!("{x}"),
            "bits {:#018x}",
            x.to_bits()
        );
    }

    /// Zeros, subnormals, the extremes, powers of ten and two, integers and
    /// their neighbours: `{}`'s bytes.
    #[test]
    fn edge_cases_print_as_display() {
        let specials = [
            0.0,
            -0.0,
            f64::MIN_POSITIVE,
            f64::MAX,
            f64::MIN,
            f64::EPSILON,
            f64::from_bits(1),
            f64::from_bits(0x000f_ffff_ffff_ffff),
            f64::NAN,
            f64::INFINITY,
            f64::NEG_INFINITY,
            0.1,
            0.2 + 0.1,
            1.0 / 3.0,
            123456789.125,
            9007199254740993.0,
        ];
        for x in specials {
            check(x);
            check(-x);
        }
        for e in -324..=308 {
            let p: f64 = format!("1e{e}").parse().unwrap();
            for x in [p, p * 3.0, p * 0.7, p.next_up(), p.next_down()] {
                check(x);
                check(-x);
            }
        }
        for e in -1074..=1023 {
            check(2f64.powi(e));
        }
        for i in 0..100_000i64 {
            check(i as f64);
            check((i * 1_000_003) as f64);
            check(i as f64 / 1000.0);
        }
    }

    /// Integral floats on both sides of 2⁵³ (the integer path's bound) and
    /// random integers below it, as `{}` prints them.
    #[test]
    fn integral_floats_print_as_display() {
        let edge = (1u64 << 53) as f64;
        for x in [edge, edge - 1.0, edge + 2.0, edge * 2.0, edge / 2.0] {
            for y in [x, x.next_up(), x.next_down()] {
                check(y);
                check(-y);
            }
        }
        let mut rng = crate::kernel::rng::stream(28, crate::kernel::rng::Stream::Disorder);
        for _ in 0..100_000 {
            let v = rng.random::<u64>() >> (11 + rng.random::<u32>() % 53);
            check(v as f64);
            check(-(v as f64));
        }
    }

    /// Random floats in every decade from 10⁻⁹ to 10¹⁸, across zmij's
    /// switch between fixed and exponent notation, as `{}` prints them.
    #[test]
    fn floats_across_the_notation_switch_print_as_display() {
        let mut rng = crate::kernel::rng::stream(29, crate::kernel::rng::Stream::Disorder);
        for e in -9..=18 {
            let scale: f64 = format!("1e{e}").parse().unwrap();
            for _ in 0..20_000 {
                let x = rng.random::<f64>() * scale;
                check(x);
                check(-x);
                check((x * 8.0).round() / 8.0);
            }
        }
    }

    /// Integers: every power of ten and its neighbours, the extremes, and
    /// random values, as `{}` prints them.
    #[test]
    fn integers_print_as_display() {
        let mut rng = crate::kernel::rng::stream(27, crate::kernel::rng::Stream::Disorder);
        let powers = (0..20).map(|e| 10u64.pow(e));
        let values = powers
            .flat_map(|p| [p - 1, p, p + 1])
            .chain([0, u64::MAX, u64::MAX - 1])
            .chain((0..100_000).map(|_| rng.random::<u64>() >> (rng.random::<u32>() % 64)));
        for v in values {
            let mut fast = b"x".to_vec();
            push_u64(&mut fast, v);
            assert_eq!(String::from_utf8(fast).unwrap(), format!("x{v}"));
        }
    }

    /// 10⁶ random floats: uniform bit patterns (every exponent) and uniform
    /// values in [0, 1) (the CSV's typical loads and fractions).
    #[test]
    fn random_floats_print_as_display() {
        let mut rng = crate::kernel::rng::stream(26, crate::kernel::rng::Stream::Disorder);
        for _ in 0..500_000 {
            check(f64::from_bits(rng.random::<u64>()));
            check(rng.random::<f64>());
        }
    }
}
