//! Physical quantities in scenario files.
//!
//! A dimensional key takes either a plain number, in the unit system of its
//! section (`[lattice]`: mm, N, MPa, s, mass in t; `[beam]`, `[cohesive]`,
//! `[time]`, `[output]`: SI), or a string `"<number> <unit>"`:
//!
//! ```toml
//! modulus = "100 MPa"            # = 100 in [lattice]
//! conductivity = "1e-3 mm^4/(N*s)"
//! solid_density = "2650 kg/m^3"  # = 2.65e-9 t/mm³ in [lattice]
//! shear_modulus = "10 GPa"       # = 1e10 Pa in [cohesive]
//! ```
//!
//! The unit is checked against the key's dimension (a stress given in `kg`
//! is an error naming the key, the unit's dimension and what would be
//! valid) and converted.  Units: `m mm cm km um µm` · `kg g t` ·
//! `s ms us µs min h` · `N mN kN MN` · `Pa kPa MPa GPa bar` · `J`, combined
//! with `*`, `·`, a space, `/`, parentheses and integer powers (`^2`, `^-1`,
//! `²`, `³`); `a/b*c` is read left to right, as (a/b)·c.
//!
//! The conversion is exact whenever the unit differs from the section's by a
//! power of ten (every unit but `min`, `h`): the decimal exponent of the
//! number is shifted and the result parsed once, so `"100 MPa"` is the very
//! same f64 as `100` in `[lattice]` and a scenario written with units runs
//! bit for bit like its plain-number twin.  Dimensionless keys, the fiber
//! bundle's thresholds (loads) and the drive's levels (multipliers) take
//! plain numbers only.

use std::fmt;
use std::marker::PhantomData;

use serde::Deserialize;
use serde::de::{self, Deserializer, Visitor};

/// Exponents of length, mass and time of a quantity.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Dim {
    /// Length exponent.
    pub l: i32,
    /// Mass exponent.
    pub m: i32,
    /// Time exponent.
    pub t: i32,
}

impl Dim {
    const fn new(l: i32, m: i32, t: i32) -> Self {
        Self { l, m, t }
    }

    fn times(self, o: Dim, k: i32) -> Self {
        // Saturating: `((m^1000)^1000)^1000` must give a wrong dimension, not an overflow.
        let f = |a: i32, b: i32| a.saturating_add(k.saturating_mul(b));
        Self::new(f(self.l, o.l), f(self.m, o.m), f(self.t, o.t))
    }
}

impl fmt::Display for Dim {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if let Some(k) = KINDS.iter().find(|k| k.dim == *self) {
            return write!(f, "{}", k.name);
        }
        let mut parts = Vec::new();
        for (s, e) in [("L", self.l), ("M", self.m), ("T", self.t)] {
            match e {
                0 => {}
                1 => parts.push(s.to_string()),
                _ => parts.push(format!("{s}^{e}")),
            }
        }
        if parts.is_empty() {
            write!(f, "dimensionless")
        } else {
            write!(f, "of dimension {}", parts.join(" "))
        }
    }
}

/// A scale factor coef·10^pow10 (kept apart so powers of ten convert exactly).
#[derive(Debug, Clone, Copy, PartialEq)]
struct Scale {
    coef: f64,
    pow10: i32,
}

impl Scale {
    const ONE: Scale = Scale {
        coef: 1.0,
        pow10: 0,
    };

    fn times(self, o: Scale, k: i32) -> Self {
        Self {
            coef: self.coef * o.coef.powi(k),
            pow10: self.pow10.saturating_add(k.saturating_mul(o.pow10)),
        }
    }
}

/// A unit system: its units of length, mass and time as powers of ten of m, kg, s.
#[derive(Debug)]
pub struct System {
    /// How error messages name it.
    pub name: &'static str,
    length_pow10: i32,
    mass_pow10: i32,
    /// Index into [`Kind::units`].
    index: usize,
}

/// SI: m, kg, s (N, Pa).
pub const SI: System = System {
    name: "SI",
    length_pow10: 0,
    mass_pow10: 0,
    index: 0,
};

/// The lattice's system: mm, t, s, so that forces are in N and stresses in MPa.
pub const MM_N_MPA: System = System {
    name: "mm, N, MPa, s",
    length_pow10: -3,
    mass_pow10: 3,
    index: 1,
};

/// What a key measures: its name, dimension, and its unit in SI and in mm–N–MPa–s.
#[derive(Debug)]
pub struct Kind {
    /// "a stress", "a length", ….
    pub name: &'static str,
    /// Its dimension.
    pub dim: Dim,
    /// Its unit in [`SI`] and in [`MM_N_MPA`].
    pub units: [&'static str; 2],
}

macro_rules! kinds {
    ($($id:ident = $name:literal, ($l:literal, $m:literal, $t:literal), $si:literal, $mm:literal;)*) => {
        $(
            #[doc = concat!("Measure of ", $name, ": ", $si, " in SI, ", $mm, " in mm–N–MPa–s.")]
            pub const $id: Kind = Kind { name: $name, dim: Dim::new($l, $m, $t), units: [$si, $mm] };
        )*
        /// Every kind, for naming dimensions in messages.
        const KINDS: &[Kind] = &[$($id),*];
    };
}

kinds! {
    LENGTH = "a length", (1, 0, 0), "m", "mm";
    AREA = "an area", (2, 0, 0), "m^2", "mm^2";
    MASS = "a mass", (0, 1, 0), "kg", "t";
    TIME = "a time", (0, 0, 1), "s", "s";
    VELOCITY = "a velocity", (1, 0, -1), "m/s", "mm/s";
    FORCE = "a force", (1, 1, -2), "N", "N";
    STRESS = "a stress (pressure)", (-1, 1, -2), "Pa", "MPa";
    STRESS_RATE = "a pressure rate", (-1, 1, -3), "Pa/s", "MPa/s";
    FOUNDATION_STIFFNESS = "a foundation stiffness (force per length per opening)", (-1, 1, -2), "N/m^2", "N/mm^2";
    FORCE_PER_LENGTH = "a force per length", (0, 1, -2), "N/m", "N/mm";
    FRACTURE_ENERGY = "a fracture energy (energy per area)", (0, 1, -2), "J/m^2", "N/mm";
    BENDING_STIFFNESS = "a bending stiffness", (3, 1, -2), "N*m^2", "N*mm^2";
    DENSITY = "a density", (-3, 1, 0), "kg/m^3", "t/mm^3";
    LINE_MASS = "a mass per length", (-1, 1, 0), "kg/m", "t/mm";
    FLUX = "a volume flux", (3, 0, -1), "m^3/s", "mm^3/s";
    PLANE_FLUX = "a flux per unit thickness", (2, 0, -1), "m^2/s", "mm^2/s";
    MOBILITY = "a mobility (k/μ)", (3, -1, 1), "m^2/(Pa*s)", "mm^4/(N*s)";
    VISCOSITY = "a viscosity", (-1, 1, -1), "Pa*s", "MPa*s";
    ENERGY = "an energy", (2, 1, -2), "J", "N*mm";
}

/// The unit symbols: SI scale and dimension.
fn symbol(s: &str) -> Option<(Scale, Dim)> {
    let p = |pow10| Scale { coef: 1.0, pow10 };
    let c = |coef| Scale { coef, pow10: 0 };
    let (l, m, t) = (Dim::new(1, 0, 0), Dim::new(0, 1, 0), Dim::new(0, 0, 1));
    let (n, pa, j) = (Dim::new(1, 1, -2), Dim::new(-1, 1, -2), Dim::new(2, 1, -2));
    Some(match s {
        "m" => (p(0), l),
        "mm" => (p(-3), l),
        "cm" => (p(-2), l),
        "km" => (p(3), l),
        "um" | "µm" | "μm" => (p(-6), l),
        "kg" => (p(0), m),
        "g" => (p(-3), m),
        "t" => (p(3), m),
        "s" => (p(0), t),
        "ms" => (p(-3), t),
        "us" | "µs" | "μs" => (p(-6), t),
        "min" => (c(60.0), t),
        "h" => (c(3600.0), t),
        "N" => (p(0), n),
        "mN" => (p(-3), n),
        "kN" => (p(3), n),
        "MN" => (p(6), n),
        "Pa" => (p(0), pa),
        "kPa" => (p(3), pa),
        "MPa" => (p(6), pa),
        "GPa" => (p(9), pa),
        "bar" => (p(5), pa),
        "J" => (p(0), j),
        _ => return None,
    })
}

/// The known unit symbols, for messages.
const SYMBOLS: &str = "m mm cm km um µm kg g t s ms us µs min h N mN kN MN Pa kPa MPa GPa bar J";

/// Longest quantity string accepted, in bytes (a number and a unit: the
/// longest sensible one, `"1.23456789e-10 mm^4/(N*s)"`, has 25).
pub const MAX_QUANTITY_BYTES: usize = 200;

/// Deepest nesting of parentheses accepted in a unit (the parser recurses once per level).
pub const MAX_UNIT_DEPTH: usize = 8;

/// A unit expression that cannot be read; every variant quotes the unit
/// ([`cut`] to [`QUOTE_CHARS`]).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum UnitError {
    /// More than [`MAX_UNIT_DEPTH`] nested parentheses.
    #[error("cannot read the unit `{unit}`: parentheses nested more than {MAX_UNIT_DEPTH} deep")]
    TooDeep {
        /// The unit.
        unit: String,
    },
    /// A `(` without its `)`.
    #[error("cannot read the unit `{unit}`: a `(` is not closed")]
    Unclosed {
        /// The unit.
        unit: String,
    },
    /// A symbol that is not a unit.
    #[error("cannot read the unit `{unit}`: unknown unit `{symbol}` (known: {SYMBOLS})")]
    Unknown {
        /// The unit.
        unit: String,
        /// The unknown symbol.
        symbol: String,
    },
    /// Something else where a factor should start.
    #[error("cannot read the unit `{unit}`: expected a unit symbol, `1` or `(`")]
    NoFactor {
        /// The unit.
        unit: String,
    },
    /// `^` without an integer of at most 1000.
    #[error("cannot read the unit `{unit}`: `^` must be followed by an integer (at most 1000)")]
    Power {
        /// The unit.
        unit: String,
    },
    /// Text left over after a complete unit.
    #[error("cannot read the unit `{unit}`: unexpected `{rest}`")]
    Unexpected {
        /// The unit.
        unit: String,
        /// What follows the unit.
        rest: String,
    },
}

/// What a quantity key accepts, for messages: "Stress here is a number in
/// MPa (mm–N–MPa–s) or a string such as \"1 MPa\"".
#[derive(Debug, Clone, PartialEq)]
pub struct Valid {
    /// The kind ("a stress").
    pub kind: &'static str,
    /// Its unit in the section's system.
    pub unit: &'static str,
    /// The system's name.
    pub system: &'static str,
}

impl fmt::Display for Valid {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "{} here is a number in {} ({}) or a string such as \"1 {}\"",
            capitalized(self.kind),
            self.unit,
            self.system,
            self.unit
        )
    }
}

/// A quantity string (`"<number> <unit>"`) that is not valid for its key;
/// `text` is the quoted [`excerpt`], `valid` what would be.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum QuantityError {
    /// Longer than [`MAX_QUANTITY_BYTES`].
    #[error(
        "{text} is {bytes} bytes long; a quantity is a number and a unit of at most {MAX_QUANTITY_BYTES} bytes. {valid}"
    )]
    TooLong {
        /// The text.
        text: String,
        /// Its length.
        bytes: usize,
        /// What would be valid.
        valid: Valid,
    },
    /// No number at the start.
    #[error("{text} does not start with a number. {valid}")]
    NoNumber {
        /// The text.
        text: String,
        /// What would be valid.
        valid: Valid,
    },
    /// A number without a unit.
    #[error("{text} has no unit: write the number unquoted or add its unit. {valid}")]
    NoUnit {
        /// The text.
        text: String,
        /// What would be valid.
        valid: Valid,
    },
    /// The number part does not parse.
    #[error("{text}: `{number}` is not a number. {valid}")]
    NotANumber {
        /// The text.
        text: String,
        /// The number part.
        number: String,
        /// What would be valid.
        valid: Valid,
    },
    /// The unit part does not parse.
    #[error("{text}: {source}. {valid}")]
    Unit {
        /// The text.
        text: String,
        /// Why the unit cannot be read.
        source: Box<UnitError>,
        /// What would be valid.
        valid: Valid,
    },
    /// A unit of another dimension.
    #[error("{text}: `{unit}` is {dim}, not {kind}. {valid}")]
    Dimension {
        /// The text.
        text: String,
        /// The unit written.
        unit: String,
        /// Its dimension.
        dim: Dim,
        /// The kind the key needs.
        kind: &'static str,
        /// What would be valid.
        valid: Valid,
    },
    /// Overflows f64.
    #[error("{text} is out of range. {valid}")]
    OutOfRange {
        /// The text.
        text: String,
        /// What would be valid.
        valid: Valid,
    },
}

/// Recursive-descent parser of a unit expression.
struct UnitParser<'a> {
    chars: Vec<char>,
    pos: usize,
    text: &'a str,
    /// Parentheses open at `pos`.
    depth: usize,
}

impl UnitParser<'_> {
    fn peek(&self) -> Option<char> {
        self.chars.get(self.pos).copied()
    }

    fn skip_spaces(&mut self) -> bool {
        let start = self.pos;
        while self.peek().is_some_and(char::is_whitespace) {
            self.pos += 1;
        }
        self.pos > start
    }

    /// The unit, cut for a message.
    fn unit(&self) -> String {
        cut(self.text)
    }

    /// expr := factor (('*' | '·' | '/' | space) factor)*
    fn expr(&mut self) -> Result<(Scale, Dim), UnitError> {
        let (mut s, mut d) = self.factor()?;
        loop {
            let spaced = self.skip_spaces();
            let sign = match self.peek() {
                Some('*' | '·') => {
                    self.pos += 1;
                    1
                }
                Some('/') => {
                    self.pos += 1;
                    -1
                }
                Some(c) if spaced && (c.is_alphabetic() || c == '(' || c == 'µ') => 1,
                _ => return Ok((s, d)),
            };
            self.skip_spaces();
            let (fs, fd) = self.factor()?;
            s = s.times(fs, sign);
            d = d.times(fd, sign);
        }
    }

    /// factor := ('(' expr ')' | symbol | '1') power?
    fn factor(&mut self) -> Result<(Scale, Dim), UnitError> {
        let base = match self.peek() {
            Some('(') => {
                if self.depth >= MAX_UNIT_DEPTH {
                    return Err(UnitError::TooDeep { unit: self.unit() });
                }
                self.depth += 1;
                self.pos += 1;
                self.skip_spaces();
                let inner = self.expr()?;
                self.skip_spaces();
                if self.peek() != Some(')') {
                    return Err(UnitError::Unclosed { unit: self.unit() });
                }
                self.pos += 1;
                self.depth -= 1;
                inner
            }
            Some('1') => {
                self.pos += 1;
                (Scale::ONE, Dim::new(0, 0, 0))
            }
            Some(c) if c.is_alphabetic() => {
                let start = self.pos;
                while self.peek().is_some_and(char::is_alphabetic) {
                    self.pos += 1;
                }
                let sym: String = self.chars[start..self.pos].iter().collect();
                symbol(&sym).ok_or_else(|| UnitError::Unknown {
                    unit: self.unit(),
                    symbol: cut(&sym),
                })?
            }
            _ => return Err(UnitError::NoFactor { unit: self.unit() }),
        };
        let k = self.power()?;
        Ok((
            Scale::ONE.times(base.0, k),
            Dim::new(0, 0, 0).times(base.1, k),
        ))
    }

    /// power := ('^' '-'? digits | '²' | '³')?
    fn power(&mut self) -> Result<i32, UnitError> {
        match self.peek() {
            Some('²') => {
                self.pos += 1;
                Ok(2)
            }
            Some('³') => {
                self.pos += 1;
                Ok(3)
            }
            Some('^') => {
                self.pos += 1;
                let neg = self.peek() == Some('-');
                if neg {
                    self.pos += 1;
                }
                let start = self.pos;
                while self.peek().is_some_and(|c| c.is_ascii_digit()) {
                    self.pos += 1;
                }
                let digits: String = self.chars[start..self.pos].iter().collect();
                let k: i32 = digits
                    .parse()
                    .ok()
                    .filter(|k: &i32| *k <= 1000)
                    .ok_or_else(|| UnitError::Power { unit: self.unit() })?;
                Ok(if neg { -k } else { k })
            }
            _ => Ok(1),
        }
    }
}

/// Parse a unit expression into its SI scale and dimension.
fn parse_unit(text: &str) -> Result<(Scale, Dim), UnitError> {
    let mut p = UnitParser {
        chars: text.chars().collect(),
        pos: 0,
        text,
        depth: 0,
    };
    p.skip_spaces();
    let r = p.expr()?;
    p.skip_spaces();
    if p.pos != p.chars.len() {
        return Err(UnitError::Unexpected {
            unit: p.unit(),
            rest: cut(&p.chars[p.pos..].iter().collect::<String>()),
        });
    }
    Ok(r)
}

/// The value of `"<number> <unit>"` as a `kind` in `system`; the message says what is wrong and what would be valid.
pub fn quantity(text: &str, kind: &Kind, system: &System) -> Result<f64, QuantityError> {
    let valid = || Valid {
        kind: kind.name,
        unit: kind.units[system.index],
        system: system.name,
    };
    if text.len() > MAX_QUANTITY_BYTES {
        return Err(QuantityError::TooLong {
            text: excerpt(text),
            bytes: text.len(),
            valid: valid(),
        });
    }
    let t = text.trim();
    let split = t
        .find(|c: char| !(c.is_ascii_digit() || matches!(c, '+' | '-' | '.' | 'e' | 'E')))
        .unwrap_or(t.len());
    // (No unit symbol starts with e or E, so the exponent cannot swallow one.)
    let (number, unit) = (t[..split].trim(), t[split..].trim());
    if number.is_empty() {
        return Err(QuantityError::NoNumber {
            text: excerpt(text),
            valid: valid(),
        });
    }
    if unit.is_empty() {
        return Err(QuantityError::NoUnit {
            text: excerpt(text),
            valid: valid(),
        });
    }
    let (mantissa, exp10) = match number.find(['e', 'E']) {
        Some(i) => (&number[..i], number[i + 1..].parse::<i32>().ok()),
        None => (number, Some(0)),
    };
    let not_a_number = || QuantityError::NotANumber {
        text: excerpt(text),
        number: number.to_string(),
        valid: valid(),
    };
    let exp10 = exp10
        .filter(|_| mantissa.parse::<f64>().is_ok())
        .ok_or_else(not_a_number)?;
    let (scale, dim) = parse_unit(unit).map_err(|source| QuantityError::Unit {
        text: excerpt(text),
        source: Box::new(source),
        valid: valid(),
    })?;
    if dim != kind.dim {
        return Err(QuantityError::Dimension {
            text: excerpt(text),
            unit: unit.to_string(),
            dim,
            kind: kind.name,
            valid: valid(),
        });
    }
    // SI value = number·scale; in the system's units divide by
    // 10^(length·l + mass·m) (its time unit is the second).
    // In i64: a written exponent may be near i32::MAX (the f64 parse then saturates to 0 or ∞).
    let pow10 = i64::from(scale.pow10)
        - i64::from(system.length_pow10) * i64::from(dim.l)
        - i64::from(system.mass_pow10) * i64::from(dim.m)
        + i64::from(exp10);
    let v: f64 = format!("{mantissa}e{pow10}")
        .parse()
        .map_err(|_| not_a_number())?;
    let v = if scale.coef == 1.0 { v } else { v * scale.coef };
    if !v.is_finite() {
        return Err(QuantityError::OutOfRange {
            text: excerpt(text),
            valid: valid(),
        });
    }
    Ok(v)
}

/// Longest text (in characters) error messages quote whole; longer text is cut by [`cut`].
pub const QUOTE_CHARS: usize = 60;

/// `text` for an error message: whole when short, otherwise its first
/// [`QUOTE_CHARS`] characters, an ellipsis and its length in bytes (a value
/// may be 100 KB long; a message should not be).
pub fn cut(text: &str) -> String {
    if text.chars().count() <= QUOTE_CHARS {
        text.to_string()
    } else {
        let head: String = text.chars().take(QUOTE_CHARS).collect();
        format!("{head}… ({} bytes)", text.len())
    }
}

/// [`cut`] in double quotes.
pub fn excerpt(text: &str) -> String {
    if text.chars().count() <= QUOTE_CHARS {
        format!("\"{text}\"")
    } else {
        let head: String = text.chars().take(QUOTE_CHARS).collect();
        format!("\"{head}…\" ({} bytes)", text.len())
    }
}

fn capitalized(s: &str) -> String {
    let mut c = s.chars();
    c.next()
        .map(|f| f.to_uppercase().chain(c).collect())
        .unwrap_or_default()
}

/// A key's measure: its [`Kind`] in the [`System`] of its section.
pub trait Measure {
    /// What the key measures.
    const KIND: &'static Kind;
    /// The unit system of the key's section.
    const SYSTEM: &'static System;
}

macro_rules! measures {
    ($system:ident: $($id:ident = $kind:ident),*) => {
        $(
            #[doc = concat!("[`", stringify!($kind), "`](super::", stringify!($kind), ") in [`", stringify!($system), "`](super::", stringify!($system), ").")]
            pub struct $id;
            impl super::Measure for $id {
                const KIND: &'static super::Kind = &super::$kind;
                const SYSTEM: &'static super::System = &super::$system;
            }
        )*
    };
}

/// Measures of `[lattice]` keys (mm, N, MPa, s).
pub mod mm {
    measures!(MM_N_MPA: Length = LENGTH, Area = AREA, Time = TIME, Velocity = VELOCITY,
        Stress = STRESS, Density = DENSITY, Flux = FLUX, Mobility = MOBILITY);
}

/// Measures of SI keys (`[beam]`, `[cohesive]`, `[time]`, `[output]`).
pub mod si {
    measures!(SI: Length = LENGTH, Time = TIME, Velocity = VELOCITY, Stress = STRESS,
        StressRate = STRESS_RATE, ForcePerLength = FORCE_PER_LENGTH,
        FoundationStiffness = FOUNDATION_STIFFNESS, FractureEnergy = FRACTURE_ENERGY,
        BendingStiffness = BENDING_STIFFNESS, Density = DENSITY, LineMass = LINE_MASS,
        PlaneFlux = PLANE_FLUX, Mobility = MOBILITY, Viscosity = VISCOSITY);
}

/// A number, or a quantity string converted to `M`'s unit.
struct Q<M>(f64, PhantomData<M>);

impl<'de, M: Measure> Deserialize<'de> for Q<M> {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct V<M>(PhantomData<M>);
        impl<M: Measure> Visitor<'_> for V<M> {
            type Value = f64;
            fn expecting(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
                let unit = M::KIND.units[M::SYSTEM.index];
                write!(
                    f,
                    "{} in {unit}, or a string such as \"1 {unit}\"",
                    M::KIND.name
                )
            }
            fn visit_f64<E: de::Error>(self, v: f64) -> Result<f64, E> {
                Ok(v)
            }
            fn visit_i64<E: de::Error>(self, v: i64) -> Result<f64, E> {
                Ok(v as f64)
            }
            fn visit_u64<E: de::Error>(self, v: u64) -> Result<f64, E> {
                Ok(v as f64)
            }
            fn visit_str<E: de::Error>(self, s: &str) -> Result<f64, E> {
                quantity(s, M::KIND, M::SYSTEM).map_err(E::custom)
            }
        }
        d.deserialize_any(V::<M>(PhantomData))
            .map(|v| Q(v, PhantomData))
    }
}

/// `deserialize_with` for an f64 key measuring `M`.
pub fn scalar<'de, D: Deserializer<'de>, M: Measure>(d: D) -> Result<f64, D::Error> {
    Ok(Q::<M>::deserialize(d)?.0)
}

/// `deserialize_with` for an optional f64 key measuring `M` (with `#[serde(default)]`).
pub fn option<'de, D: Deserializer<'de>, M: Measure>(d: D) -> Result<Option<f64>, D::Error> {
    Ok(Option::<Q<M>>::deserialize(d)?.map(|q| q.0))
}

/// `deserialize_with` for a pair [x, y] measuring `M`.
pub fn pair<'de, D: Deserializer<'de>, M: Measure>(d: D) -> Result<[f64; 2], D::Error> {
    let [a, b] = <[Q<M>; 2]>::deserialize(d)?;
    Ok([a.0, b.0])
}

/// `deserialize_with` for an optional pair measuring `M` (with `#[serde(default)]`).
pub fn option_pair<'de, D: Deserializer<'de>, M: Measure>(
    d: D,
) -> Result<Option<[f64; 2]>, D::Error> {
    Ok(Option::<[Q<M>; 2]>::deserialize(d)?.map(|[a, b]| [a.0, b.0]))
}

/// `deserialize_with` for a list of values measuring `M`.
pub fn list<'de, D: Deserializer<'de>, M: Measure>(d: D) -> Result<Vec<f64>, D::Error> {
    Ok(Vec::<Q<M>>::deserialize(d)?
        .into_iter()
        .map(|q| q.0)
        .collect())
}

/// `deserialize_with` for a list of pairs measuring `M`.
pub fn pair_list<'de, D: Deserializer<'de>, M: Measure>(d: D) -> Result<Vec<[f64; 2]>, D::Error> {
    Ok(Vec::<[Q<M>; 2]>::deserialize(d)?
        .into_iter()
        .map(|[a, b]| [a.0, b.0])
        .collect())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn mm(text: &str, kind: &Kind) -> Result<f64, String> {
        quantity(text, kind, &MM_N_MPA).map_err(|e| e.to_string())
    }

    #[test]
    fn powers_of_ten_convert_exactly() {
        // The very f64 the plain number would give, not a product with rounding.
        assert_eq!(mm("100 MPa", &STRESS), Ok(100.0));
        assert_eq!(mm("1e8 Pa", &STRESS), Ok(100.0));
        assert_eq!(mm("0.1 GPa", &STRESS), Ok(100.0));
        assert_eq!(mm("3e-2 mm^3/s", &FLUX), Ok(3e-2));
        assert_eq!(mm("3e-11 m^3/s", &FLUX), Ok(3e-2));
        assert_eq!(mm("2650 kg/m^3", &DENSITY), Ok(2.65e-9));
        assert_eq!(mm("2.65e-9 t/mm³", &DENSITY), Ok(2.65e-9));
        assert_eq!(mm("1e-3 mm^4/(N*s)", &MOBILITY), Ok(1e-3));
        assert_eq!(mm("1e-3 mm^4 / (N s)", &MOBILITY), Ok(1e-3));
        assert_eq!(mm("1e-15 m^2/(Pa*s)", &MOBILITY), Ok(1e-3));
        assert_eq!(mm("0.5 mm", &LENGTH), Ok(0.5));
        assert_eq!(mm("2 cm", &LENGTH), Ok(20.0));
        assert_eq!(mm("1 mm²", &AREA), Ok(1.0));
        assert_eq!(quantity("10 GPa", &STRESS, &SI), Ok(1e10));
        assert_eq!(quantity("1e-3 Pa*s", &VISCOSITY, &SI), Ok(1e-3));
        assert!(quantity("1 mPa", &STRESS, &SI).is_err()); // not a known symbol
        assert_eq!(quantity("2 kN/m", &FORCE_PER_LENGTH, &SI), Ok(2000.0));
        assert_eq!(quantity("5 N*m^2", &BENDING_STIFFNESS, &SI), Ok(5.0));
        assert_eq!(quantity("1e-4 m^2/s", &PLANE_FLUX, &SI), Ok(1e-4));
        assert_eq!(quantity("250 ms", &TIME, &SI), Ok(0.25));
    }

    #[test]
    fn other_factors_and_operator_order() {
        assert_eq!(quantity("2 min", &TIME, &SI), Ok(120.0));
        assert_eq!(quantity("1 h", &TIME, &SI), Ok(3600.0));
        // a/b*c = (a/b)·c: kg/m*s is M L⁻¹ T, not M L⁻¹ T⁻¹.
        assert!(quantity("1 kg/m*s", &VISCOSITY, &SI).is_err());
        assert_eq!(quantity("1 kg/m/s", &VISCOSITY, &SI), Ok(1.0));
        assert_eq!(quantity("1 kg m^-1 s^-1", &VISCOSITY, &SI), Ok(1.0));
        assert_eq!(quantity("3 1/s*m", &VELOCITY, &SI), Ok(3.0));
    }

    #[test]
    fn wrong_units_name_the_dimension_and_what_is_valid() {
        let e = mm("100 kg", &STRESS).unwrap_err();
        assert!(e.contains("`kg` is a mass, not a stress"), "{e}");
        assert!(e.contains("number in MPa (mm, N, MPa, s)"), "{e}");
        assert!(e.contains("\"1 MPa\""), "{e}");
        let e = mm("1 mm^2/s", &FLUX).unwrap_err();
        assert!(
            e.contains("is a flux per unit thickness, not a volume flux"),
            "{e}"
        );
        let e = mm("1 kg*m", &STRESS).unwrap_err();
        assert!(e.contains("of dimension L M"), "{e}");
        let e = mm("100 GPaa", &STRESS).unwrap_err();
        assert!(
            e.contains("unknown unit `GPaa`") && e.contains("known: m mm"),
            "{e}"
        );
        let e = mm("100", &STRESS).unwrap_err();
        assert!(e.contains("has no unit"), "{e}");
        let e = mm("MPa", &STRESS).unwrap_err();
        assert!(e.contains("does not start with a number"), "{e}");
        let e = mm("1.2.3 MPa", &STRESS).unwrap_err();
        assert!(e.contains("is not a number"), "{e}");
        let e = mm("1 (mm", &LENGTH).unwrap_err();
        assert!(e.contains("not closed"), "{e}");
        let e = mm("1 mm^", &LENGTH).unwrap_err();
        assert!(e.contains("integer"), "{e}");
        let e = mm("1e400 MPa", &STRESS).unwrap_err();
        assert!(e.contains("out of range"), "{e}");
    }

    #[test]
    fn deep_and_long_units_are_refused_not_recursed_into() {
        // 30 000 nested parentheses used to overflow the stack (abort).
        let deep = format!("1 {}mm{}", "(".repeat(30_000), ")".repeat(30_000));
        let e = mm(&deep, &LENGTH).unwrap_err();
        assert!(
            e.contains("is 60004 bytes long") && e.contains("at most 200 bytes"),
            "{e}"
        );
        assert!(e.len() < 600, "the message quotes an excerpt: {e}");
        let nested = format!("1 {}mm{}", "(".repeat(9), ")".repeat(9));
        let e = mm(&nested, &LENGTH).unwrap_err();
        assert!(e.contains("nested more than 8 deep"), "{e}");
        let ok = format!("1 {}mm{}", "(".repeat(8), ")".repeat(8));
        assert_eq!(mm(&ok, &LENGTH), Ok(1.0));
        assert_eq!(
            mm("1e2147483647 um", &LENGTH).map_err(|e| e.contains("out of range")),
            Err(true)
        );
        assert_eq!(mm("1e-2147483648 km", &LENGTH), Ok(0.0));
        let e = mm("1 ((((m^1000)^1000)^1000)^1000)", &LENGTH).unwrap_err();
        assert!(e.contains("not a length"), "{e}");
        let e = mm("1 mm^99999999999", &LENGTH).unwrap_err();
        assert!(e.contains("at most 1000"), "{e}");
        let e = mm(&format!("1 {}", "x".repeat(150)), &LENGTH).unwrap_err();
        assert!(
            e.contains("unknown unit") && e.contains("(150 bytes)"),
            "{e}"
        );
    }

    #[derive(Debug, Deserialize)]
    struct Keys {
        #[serde(deserialize_with = "scalar::<_, mm::Stress>")]
        modulus: f64,
        #[serde(default, deserialize_with = "option::<_, mm::Area>")]
        area: Option<f64>,
        #[serde(default, deserialize_with = "pair_list::<_, mm::Length>")]
        probes: Vec<[f64; 2]>,
        #[serde(default, deserialize_with = "list::<_, mm::Time>")]
        stations: Vec<f64>,
    }

    #[test]
    fn keys_take_numbers_and_quantities() {
        let k: Keys = toml::from_str(
            "modulus = \"0.1 GPa\"\narea = 2\nprobes = [[\"1 cm\", 5], [0.5, \"500 um\"]]\nstations = [\"2 ms\", 1]",
        )
        .unwrap();
        assert_eq!(k.modulus, 100.0);
        assert_eq!(k.area, Some(2.0));
        assert_eq!(k.probes, vec![[10.0, 5.0], [0.5, 0.5]]);
        assert_eq!(k.stations, vec![2e-3, 1.0]);
        let k: Keys = toml::from_str("modulus = 100").unwrap();
        assert_eq!((k.modulus, k.area), (100.0, None));
        let e = toml::from_str::<Keys>("\nmodulus = \"100 kg\"")
            .unwrap_err()
            .to_string();
        assert!(e.contains("line 2") && e.contains("`kg` is a mass"), "{e}");
        let e = toml::from_str::<Keys>("modulus = true")
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("a stress (pressure) in MPa, or a string such as \"1 MPa\""),
            "{e}"
        );
    }
}
