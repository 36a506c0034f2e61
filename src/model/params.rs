//! User-facing parameters: the key table, overrides by key, and validation.
//!
//! `key_table!` below is the ONE place a parameter is declared: its field, key, unit, default,
//! allowed range and meaning. It generates [`KEYS`] (read by the spec reader, the output columns
//! and the docs), the [`Params`] a user sets, the validated [`Inputs`] of a case, setting by key
//! and reading by key. Adding a key is one row; the physics then reads `inputs.<field>`.
//!
//! [`Params::resolve`] validates against an [`OilCatalog`] and returns a
//! [`Cylinder`]: the checked, fully numeric case with its derived quantities.

use super::error::ParamError;
use super::oil::{Oil, OilCatalog};
use super::Cylinder;

/// Direction of the move before the stop.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Direction {
    /// s = +1: the piston moves up, oil flows into the lower chamber.
    Hoist,
    /// s = -1: the piston moves down.
    Lower,
}

impl Direction {
    /// The sign s of MODEL.md.
    pub fn sign(self) -> f64 {
        match self {
            Direction::Hoist => 1.0,
            Direction::Lower => -1.0,
        }
    }
    /// `"hoist"` or `"lower"`.
    pub fn as_str(self) -> &'static str {
        match self {
            Direction::Hoist => "hoist",
            Direction::Lower => "lower",
        }
    }
    /// Parse `"hoist"` or `"lower"`.
    pub fn parse(s: &str) -> Result<Self, ParamError> {
        match s.trim() {
            "hoist" => Ok(Direction::Hoist),
            "lower" => Ok(Direction::Lower),
            other => Err(ParamError::BadValue {
                key: "direction".into(),
                value: other.to_string(),
                allowed: "\"hoist\" or \"lower\"".into(),
            }),
        }
    }
}

impl std::fmt::Display for Direction {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.as_str())
    }
}

/// What the valve does at the stop (docs/MODEL.md (Model extensions), `hold`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Hold {
    /// Both chambers are shut off (the paper's valve).
    Locked,
    /// The rod (upper) chamber is opened to the tank through the vent conductance G.
    RodVented,
}

impl Hold {
    /// `"locked"` or `"rod_vented"`.
    pub fn as_str(self) -> &'static str {
        match self {
            Hold::Locked => "locked",
            Hold::RodVented => "rod_vented",
        }
    }
    /// Parse `"locked"` or `"rod_vented"`.
    pub fn parse(s: &str) -> Result<Self, ParamError> {
        match s.trim() {
            "locked" => Ok(Hold::Locked),
            "rod_vented" => Ok(Hold::RodVented),
            other => Err(ParamError::BadValue {
                key: "hold".into(),
                value: other.to_string(),
                allowed: "\"locked\" or \"rod_vented\"".into(),
            }),
        }
    }
}

impl std::fmt::Display for Hold {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.as_str())
    }
}

/// What kind of value a key takes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum KeyKind {
    /// A finite number.
    Number,
    /// `"hoist"` or `"lower"`.
    Direction,
    /// The name of an oil.
    Oil,
    /// `"locked"` or `"rod_vented"`.
    Hold,
}

/// The allowed range of a numeric key on its own (checks between keys, such as rod < bore, are
/// in [`Params::resolve`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Range {
    /// Lower bound.
    pub lo: f64,
    /// Whether `lo` itself is excluded.
    pub lo_open: bool,
    /// Upper bound.
    pub hi: f64,
    /// Whether `hi` itself is excluded.
    pub hi_open: bool,
    /// Why, in words, for the error message.
    pub why: &'static str,
}

impl Range {
    /// Any finite number.
    pub const ANY: Range = Range { lo: f64::NEG_INFINITY, lo_open: true, hi: f64::INFINITY, hi_open: true, why: "" };
    /// (0, ∞).
    pub const POSITIVE: Range = Range { lo: 0.0, lo_open: true, hi: f64::INFINITY, hi_open: true, why: "must be positive" };
    /// [lo, hi).
    pub const fn half_open(lo: f64, hi: f64, why: &'static str) -> Range {
        Range { lo, lo_open: false, hi, hi_open: true, why }
    }
    /// [lo, hi].
    pub const fn closed(lo: f64, hi: f64, why: &'static str) -> Range {
        Range { lo, lo_open: false, hi, hi_open: false, why }
    }
    /// [lo, ∞).
    pub const fn at_least(lo: f64, why: &'static str) -> Range {
        Range { lo, lo_open: false, hi: f64::INFINITY, hi_open: true, why }
    }
    /// Whether `x` is inside.
    pub fn contains(&self, x: f64) -> bool {
        (if self.lo_open { x > self.lo } else { x >= self.lo }) && (if self.hi_open { x < self.hi } else { x <= self.hi })
    }
    /// The interval as text, e.g. `(0, inf)` or `[-101325, inf)`.
    pub fn allowed(&self) -> String {
        let b = |x: f64| if x == f64::INFINITY { "inf".to_string() } else if x == f64::NEG_INFINITY { "-inf".to_string() } else { x.to_string() };
        format!("{}{}, {}{}", if self.lo_open { "(" } else { "[" }, b(self.lo), b(self.hi), if self.hi_open { ")" } else { "]" })
    }
}

/// One row of the key table.
#[derive(Debug, Clone, Copy)]
pub struct KeySpec {
    /// The key, as in specs and on the command line.
    pub key: &'static str,
    /// SI unit (`-` for none).
    pub unit: &'static str,
    /// What kind of value it takes.
    pub kind: KeyKind,
    /// The default, as text for docs (`required`, `from the oil`).
    pub default: &'static str,
    /// The allowed range of a numeric key on its own.
    pub range: Range,
    /// What it means.
    pub meaning: &'static str,
    /// The range of values a real hoist cylinder has (lo, hi). Outside it the value is almost
    /// surely a unit mistake (mm typed for m, bar for Pa): refused with a hint unless the study
    /// says `allow_implausible = true` (`--allow-implausible`). `None`: any allowed value is
    /// plausible.
    pub plausible: Option<(f64, f64)>,
}

/// A value given to a key: from the CLI (`--set key=value`) or a TOML spec.
#[derive(Debug, Clone, PartialEq)]
pub enum Value {
    /// A number.
    Num(f64),
    /// A string (`direction`, `oil`).
    Str(String),
}

impl std::fmt::Display for Value {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Value::Num(x) => write!(f, "{x}"),
            Value::Str(s) => write!(f, "{s:?}"),
        }
    }
}

/// The reader of one key of [`Inputs`] ([`Inputs::accessor`]).
pub type InputAccessor = for<'a> fn(&'a Inputs) -> KeyValue<'a>;

/// A resolved value, read by key from [`Inputs::get`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum KeyValue<'a> {
    /// A number.
    Num(f64),
    /// A string.
    Str(&'a str),
}

/// The types a key's value can have, and how a [`Value`] becomes one.
pub trait KeyType: Sized {
    /// The kind of key it is.
    const KIND: KeyKind;
    /// Convert, or say what was expected.
    fn from_value(key: &str, value: Value) -> Result<Self, ParamError>;
    /// Read it back.
    fn key_value(&self) -> KeyValue<'_>;
}

fn wrong_type(key: &str, v: Value, expected: &'static str) -> ParamError {
    ParamError::WrongType { key: key.to_string(), value: v.to_string(), expected }
}

impl KeyType for f64 {
    const KIND: KeyKind = KeyKind::Number;
    fn from_value(key: &str, value: Value) -> Result<Self, ParamError> {
        match value {
            Value::Num(x) if x.is_finite() => Ok(x),
            Value::Num(x) => Err(ParamError::NonFinite { key: key.to_string(), value: x }),
            v => Err(wrong_type(key, v, "a number")),
        }
    }
    fn key_value(&self) -> KeyValue<'_> {
        KeyValue::Num(*self)
    }
}

impl KeyType for Direction {
    const KIND: KeyKind = KeyKind::Direction;
    fn from_value(key: &str, value: Value) -> Result<Self, ParamError> {
        match value {
            Value::Str(s) => Direction::parse(&s),
            v => Err(wrong_type(key, v, "a string, \"hoist\" or \"lower\"")),
        }
    }
    fn key_value(&self) -> KeyValue<'_> {
        KeyValue::Str(self.as_str())
    }
}

impl KeyType for Hold {
    const KIND: KeyKind = KeyKind::Hold;
    fn from_value(key: &str, value: Value) -> Result<Self, ParamError> {
        match value {
            Value::Str(s) => Hold::parse(&s),
            v => Err(wrong_type(key, v, "a string, \"locked\" or \"rod_vented\"")),
        }
    }
    fn key_value(&self) -> KeyValue<'_> {
        KeyValue::Str(self.as_str())
    }
}

/// The name of an oil.
impl KeyType for String {
    const KIND: KeyKind = KeyKind::Oil;
    fn from_value(key: &str, value: Value) -> Result<Self, ParamError> {
        match value {
            Value::Str(s) => Ok(s),
            v => Err(wrong_type(key, v, "a string naming an oil")),
        }
    }
    fn key_value(&self) -> KeyValue<'_> {
        KeyValue::Str(self)
    }
}

/// Where a [`Params`] field keeps its value: plainly, or `Option` (required, or from the oil).
trait Slot {
    type Item: KeyType;
    fn put(&mut self, v: Self::Item);
}
impl<T: KeyType> Slot for T {
    type Item = T;
    fn put(&mut self, v: T) {
        *self = v;
    }
}
impl<T: KeyType> Slot for Option<T> {
    type Item = T;
    fn put(&mut self, v: T) {
        *self = Some(v);
    }
}

// How an `Inputs` field is resolved from its `Params` field.
fn given<T: Clone>(v: &T, _: &Oil, _: &'static str) -> Result<T, ParamError> {
    Ok(v.clone())
}
fn required<T: Clone>(v: &Option<T>, _: &Oil, key: &'static str) -> Result<T, ParamError> {
    v.clone().ok_or(ParamError::Missing { key })
}
fn oil_name(_: &String, oil: &Oil, _: &'static str) -> Result<String, ParamError> {
    Ok(oil.name.clone())
}

macro_rules! key_table {
    (@plausible) => { None };
    (@plausible $lo:expr, $hi:expr) => { Some(($lo, $hi)) };
    ($( $field:ident $key:literal : $pty:ty => $ity:ty = $default:expr, $resolve:expr, $dtext:literal, $unit:literal, $range:expr, $doc:literal $(, plausible($plo:expr, $phi:expr))? ; )*) => {
        /// Every parameter key, in MODEL.md order.
        pub const KEYS: &[KeySpec] = &[$(
            KeySpec { key: $key, unit: $unit, kind: <$ity as KeyType>::KIND, default: $dtext, range: $range, meaning: $doc, plausible: key_table!(@plausible $($plo, $phi)?) },
        )*];

        /// The parameters of one run, as a user sets them. `None` in `h` or `direction` means
        /// unset (both are required); in `bulk_modulus`, `density` or `viscosity_cst` it means
        /// "from the oil".
        #[derive(Debug, Clone, PartialEq)]
        pub struct Params { $( #[doc = $doc] pub $field: $pty, )* }

        impl Default for Params {
            /// The MODEL.md defaults (Table 1 of the paper). `H` and `direction` are unset.
            fn default() -> Self {
                Params { $( $field: $default, )* }
            }
        }

        /// Validated inputs of one run, every oil property filled in. Built by [`Params::resolve`].
        #[derive(Debug, Clone, PartialEq)]
        pub struct Inputs { $( #[doc = $doc] pub $field: $ity, )* }

        impl Params {
            /// Set one key (already known to exist) from a value of the right type.
            fn put(&mut self, key: &str, value: Value) -> Result<(), ParamError> {
                match key {
                    $( $key => Slot::put(&mut self.$field, <$ity as KeyType>::from_value(key, value)?), )*
                    other => unreachable!("key {other} is in KEYS"),
                }
                Ok(())
            }

            /// Every field resolved, oil properties filled in (no range checks).
            fn inputs(&self, oil: &Oil) -> Result<Inputs, ParamError> {
                Ok(Inputs { $( $field: ($resolve)(&self.$field, oil, $key)?, )* })
            }
        }

        impl Inputs {
            /// The value of key `key`, if it is one.
            pub fn get(&self, key: &str) -> Option<KeyValue<'_>> {
                match key {
                    $( $key => Some(KeyType::key_value(&self.$field)), )*
                    _ => None,
                }
            }

            /// Every key's value, in the order of [`KEYS`] (no key looked up by name).
            pub fn values(&self) -> impl Iterator<Item = KeyValue<'_>> {
                [$( KeyType::key_value(&self.$field), )*].into_iter()
            }

            /// The reader of key `key`, if it is one: [`Inputs::get`] with the key looked up
            /// once, for a caller that reads the same key of many cases (a dataset column).
            pub fn accessor(key: &str) -> Option<InputAccessor> {
                match key {
                    $( $key => Some(|i: &Inputs| KeyType::key_value(&i.$field)), )*
                    _ => None,
                }
            }
        }
    };
}

const POS: Range = Range::POSITIVE;
const NONNEG: Range = Range::at_least(0.0, "must not be negative");

key_table! {
//  field   key             Params => Inputs       default              resolve   default text        unit      range    meaning
    mass "mass": f64 => f64 = 50010.0, given, "50010", "kg", POS, "equivalent mass: piston, rod, load", plausible(100.0, 1e7);
    stroke "stroke": f64 => f64 = 10.0, given, "10", "m", POS, "cylinder stroke", plausible(0.05, 50.0);
    bore "bore": f64 => f64 = 0.3, given, "0.3", "m", POS, "cylinder bore diameter", plausible(0.01, 5.0);
    rod "rod": f64 => f64 = 0.2, given, "0.2", "m", POS, "piston rod diameter", plausible(0.01, 5.0);
    speed "speed": f64 => f64 = 2.0 / 60.0, given, "2/60", "m/s", POS, "hoisting/lowering speed", plausible(1e-4, 1.0);
    h "H": Option<f64> => f64 = None, required, "required", "m", Range::ANY, "start position: piston distance from the lower bottom";
    direction "direction": Option<Direction> => Direction = None, required, "required", "-", Range::ANY, "hoist (s=+1) or lower (s=-1)";
    oil "oil": String => String = "ISO VG32".to_string(), oil_name, "ISO VG32", "-", Range::ANY, "a named oil (built in or user-defined)";
    k_delta "k_delta": f64 => f64 = 2.0e4, given, "2e4", "-", POS, "bore over annular gap, d/delta (Eq. 12)", plausible(10.0, 1e6);
    k_l "k_l": f64 => f64 = 1.0, given, "1", "-", POS, "piston length over bore, l/d (Eq. 12)", plausible(0.01, 100.0);
    t_move "t_move": f64 => f64 = 5.0, given, "5", "s", POS, "time at which the valve closes", plausible(0.01, 1e4);
    t_end "t_end": f64 => f64 = 15.0, given, "15", "s", Range::ANY, "end of the simulated record", plausible(0.01, 1e5);
    t_ramp "t_ramp": f64 => f64 = 0.0, given, "0", "s", Range::ANY, "valve ramp time at start and at stop (0 = step)", plausible(0.0, 100.0);
    dead_length "dead_length": f64 => f64 = 0.05, given, "0.05", "m", POS, "dead volume of each chamber as a length of its own area", plausible(1e-4, 5.0);
    p_back "p_back": f64 => f64 = 1.0e6, given, "1e6", "Pa",
        Range::at_least(-101_325.0, "a gauge pressure cannot be below vacuum"),
        "initial (gauge) pressure of the upper, rod-side chamber", plausible(-101_325.0, 1e8);
    bulk_modulus "bulk_modulus": Option<f64> => f64 = None, |v: &Option<f64>, o: &Oil, _| Ok(v.unwrap_or(o.bulk_modulus)),
        "from the oil", "Pa", POS, "effective bulk modulus (overrides the oil's)", plausible(1e7, 1e10);
    density "density": Option<f64> => f64 = None, |v: &Option<f64>, o: &Oil, _| Ok(v.unwrap_or(o.density)),
        "from the oil", "kg/m^3", POS, "oil density (overrides the oil's)", plausible(100.0, 3000.0);
    viscosity_cst "viscosity_cst": Option<f64> => f64 = None, |v: &Option<f64>, o: &Oil, _| Ok(v.unwrap_or(o.viscosity_cst)),
        "from the oil", "cSt", POS, "kinematic viscosity (overrides the oil's)", plausible(0.1, 1e5);
    p_cav "p_cav": f64 => f64 = -1.0e5, given, "-1e5", "Pa", Range::ANY, "a chamber pressure below this flags cavitation";
    g "g": f64 => f64 = 9.81, given, "9.81", "m/s^2", POS, "gravity", plausible(1.0, 30.0);
    // docs/MODEL.md (Model extensions): every term is off by default (the paper model, bit-identical).
    air_fraction "air_fraction": f64 => f64 = 0.0, given, "0", "-",
        Range::half_open(0.0, 0.2, "the undissolved air fraction must lie in [0, 0.2)"),
        "undissolved air volume per liquid volume, at atmospheric pressure";
    polytropic_index "polytropic_index": f64 => f64 = 1.0, given, "1", "-",
        Range::closed(1.0, 1.4, "1 is isothermal, 1.4 adiabatic"), "polytropic index n of the air";
    p_atm "p_atm": f64 => f64 = 101_325.0, given, "101325", "Pa", POS, "atmospheric pressure (gauge to absolute)", plausible(5e4, 2e5);
    wall_compliance "wall_compliance": f64 => f64 = 0.0, given, "0", "1/Pa", NONNEG,
        "1/beta of barrel, hoses and pipes together (0 = rigid)", plausible(0.0, 1e-8);
    leak_internal "leak_internal": f64 => f64 = 0.0, given, "0", "m^3/(s*Pa)", NONNEG,
        "laminar leakage across the piston, lower to upper", plausible(0.0, 1e-8);
    leak_external_lower "leak_external_lower": f64 => f64 = 0.0, given, "0", "m^3/(s*Pa)", NONNEG,
        "leakage from the lower chamber to tank", plausible(0.0, 1e-8);
    leak_external_upper "leak_external_upper": f64 => f64 = 0.0, given, "0", "m^3/(s*Pa)", NONNEG,
        "leakage from the upper chamber to tank (rod seal)", plausible(0.0, 1e-8);
    friction_coulomb "friction_coulomb": f64 => f64 = 0.0, given, "0", "N", NONNEG,
        "Coulomb force of the seals at zero pressure", plausible(0.0, 1e7);
    friction_pressure "friction_pressure": f64 => f64 = 0.0, given, "0", "N/Pa", NONNEG,
        "growth of the Coulomb force with chamber pressure", plausible(0.0, 1.0);
    friction_breakaway_ratio "friction_breakaway_ratio": f64 => f64 = 1.0, given, "1", "-",
        Range::at_least(1.0, "the breakaway force is at least the Coulomb force"),
        "breakaway force over Coulomb force (1 = no Stribeck peak)";
    friction_v_breakaway "friction_v_breakaway": f64 => f64 = 0.005, given, "0.005", "m/s", POS,
        "velocity of the breakaway (Stribeck) peak", plausible(1e-5, 1.0);
    friction_viscous "friction_viscous": f64 => f64 = 0.0, given, "0", "N*s/m", NONNEG,
        "seal viscous friction, added to Eq. 13's c", plausible(0.0, 1e8);
    stop_stiffness "stop_stiffness": f64 => f64 = 0.0, given, "0", "N/m", NONNEG,
        "end-stop contact stiffness at x = 0 and x = S (0 = no end stops)", plausible(0.0, 1e13);
    stop_damping "stop_damping": f64 => f64 = 0.0, given, "0", "N*s/m", NONNEG, "end-stop contact damping", plausible(0.0, 1e10);
    hold "hold": Hold => Hold = Hold::Locked, given, "locked", "-", Range::ANY,
        "what the valve does at the stop: locked, or rod_vented (rod chamber to tank)";
    vent_conductance "vent_conductance": f64 => f64 = 1e-8, given, "1e-8", "m^3/(s*Pa)", POS,
        "rod chamber to tank conductance when hold = rod_vented", plausible(1e-14, 1e-4);
    p_tank "p_tank": f64 => f64 = 0.0, given, "0", "Pa", Range::ANY, "tank pressure (gauge) of the vent line", plausible(-101_325.0, 1e7);
}

/// The smallest plausible magnitude of a nonzero gauge pressure whose range spans 0, Pa.
pub const SMALL_PRESSURE: f64 = 1e3;

/// Check `value` of key `spec` against its plausible range (a no-op for keys without one).
pub fn check_plausible(spec: &KeySpec, value: f64) -> Result<(), ParamError> {
    let Some((lo, hi)) = spec.plausible else { return Ok(()) };
    // A gauge pressure whose plausible range spans 0 (p_back, p_tank): 0 is plausible, but a
    // value of a few pascals is no real pressure; it is bar or MPa typed for Pa.
    if spec.unit == "Pa" && lo < 0.0 && hi > 0.0 && value != 0.0 && value.abs() < SMALL_PRESSURE {
        let (lo, hi) = if value > 0.0 { (SMALL_PRESSURE, hi) } else { (lo, -SMALL_PRESSURE) };
        let hint = format!(
            ": did you mean bar? (give pascals: {value} bar = {:e} Pa; 0 and |p| >= {SMALL_PRESSURE} Pa are plausible)",
            value * 1e5
        );
        return Err(ParamError::Implausible { key: spec.key.to_string(), value, unit: spec.unit.to_string(), lo, hi, hint });
    }
    if (lo..=hi).contains(&value) {
        return Ok(());
    }
    let within = |x: f64| (lo..=hi).contains(&x) && x != 0.0;
    // The usual slips: millimetres for metres, bar or MPa for pascals, tonnes for kilograms,
    // mm/s or m/min for m/s.
    let hint = match spec.unit {
        "m" if within(value * 1e-3) => ": did you mean millimetres? (give metres: 300 mm = 0.3 m)".to_string(),
        "m" if within(value * 1e-2) => ": did you mean centimetres? (give metres)".to_string(),
        "Pa" if within(value * 1e5) => ": did you mean bar? (give pascals: 1 bar = 1e5 Pa)".to_string(),
        "Pa" if within(value * 1e6) => ": did you mean MPa? (give pascals: 1 MPa = 1e6 Pa)".to_string(),
        "Pa" if within(value * 1e9) => format!(": did you mean GPa? (give pascals: {value} GPa = {:e} Pa)", value * 1e9),
        "kg" if value < lo && within(value * 1e3) => ": did you mean tonnes? (give kilograms: 50 t = 50000 kg)".to_string(),
        "m/s" if within(value / 60.0) && within(value * 1e-3) => format!(
            ": did you mean m/min or mm/s? (give m/s: {value} m/min = {:.4} m/s, {value} mm/s = {} m/s)",
            value / 60.0,
            value * 1e-3
        ),
        "m/s" if within(value * 1e-3) => ": did you mean mm/s? (give m/s)".to_string(),
        "m/s" if within(value / 60.0) => format!(": did you mean m/min? (give m/s: {value} m/min = {:.4} m/s)", value / 60.0),
        _ => String::new(),
    };
    Err(ParamError::Implausible { key: spec.key.to_string(), value, unit: spec.unit.to_string(), lo, hi, hint })
}

impl Inputs {
    /// Every numeric input against its plausible range ([`check_plausible`]).
    pub fn check_plausible(&self) -> Result<(), ParamError> {
        for (k, v) in KEYS.iter().zip(self.values()) {
            if let KeyValue::Num(x) = v {
                check_plausible(k, x)?;
            }
        }
        Ok(())
    }
}

/// Keys whose value, when not set, comes from the oil.
pub const FROM_OIL: &[&str] = &["bulk_modulus", "density", "viscosity_cst"];

/// Look a key up; an unknown key is an error that suggests the nearest known one.
pub fn key_spec(key: &str) -> Result<&'static KeySpec, ParamError> {
    KEYS.iter().find(|k| k.key == key).ok_or_else(|| ParamError::UnknownKey {
        key: key.to_string(),
        suggestion: suggest(key, KEYS.iter().map(|k| k.key)),
    })
}

/// The nearest candidate to `word` (Jaro-Winkler, case-insensitive), if any is reasonably near.
pub fn suggest<'a>(word: &str, candidates: impl IntoIterator<Item = &'a str>) -> Option<String> {
    let w = word.to_lowercase();
    candidates
        .into_iter()
        .map(|c| (strsim::jaro_winkler(&w, &c.to_lowercase()), c))
        .filter(|(score, _)| *score > 0.7)
        .max_by(|a, b| a.0.total_cmp(&b.0))
        .map(|(_, c)| c.to_string())
}

impl Params {
    /// Defaults with the two required keys set.
    pub fn new(h: f64, direction: Direction) -> Self {
        Params { h: Some(h), direction: Some(direction), ..Params::default() }
    }

    /// Set one key. Numbers must be finite; strings go to `direction`, `oil` and `hold`.
    pub fn set(&mut self, key: &str, value: Value) -> Result<(), ParamError> {
        let spec = key_spec(key)?;
        self.put(spec.key, value)
    }

    /// Set one key from text, as on the command line: numbers are parsed, strings kept.
    pub fn set_str(&mut self, key: &str, text: &str) -> Result<(), ParamError> {
        let spec = key_spec(key)?;
        let value = match spec.kind {
            KeyKind::Number => Value::Num(text.trim().parse::<f64>().map_err(|_| ParamError::WrongType {
                key: key.to_string(),
                value: text.to_string(),
                expected: "a number",
            })?),
            _ => Value::Str(text.to_string()),
        };
        self.set(key, value)
    }

    /// Validate and resolve into a [`Cylinder`]: oil properties filled in, derived quantities
    /// computed. Every check of MODEL.md is here, so a `Cylinder` is always sound: each number
    /// finite, each key in its own range (the key table), then the checks between keys.
    pub fn resolve(&self, oils: &OilCatalog) -> Result<Cylinder, ParamError> {
        self.h.ok_or(ParamError::Missing { key: "H" })?;
        self.direction.ok_or(ParamError::Missing { key: "direction" })?;
        let oil: &Oil = oils.get(&self.oil)?;
        let p = self.inputs(oil)?;
        let numbers = || KEYS.iter().zip(p.values()).filter_map(|(k, v)| match v {
            KeyValue::Num(x) => Some((k, x)),
            _ => None,
        });
        for (k, value) in numbers() {
            if !value.is_finite() {
                return Err(ParamError::NonFinite { key: k.key.into(), value });
            }
        }
        for (k, value) in numbers() {
            if !k.range.contains(value) {
                return Err(range(k.key, value, &k.range.allowed(), k.range.why));
            }
        }
        // Checks between keys.
        if p.rod >= p.bore {
            return Err(range("rod", p.rod, &format!("(0, bore = {})", p.bore), "the rod must be thinner than the bore"));
        }
        if !(0.0..=p.stroke).contains(&p.h) {
            let why = if p.h > p.stroke && (0.0..=p.stroke).contains(&(p.h * 1e-3)) {
                format!("the start position must lie in the stroke; did you mean millimetres? (give metres: {} mm = {} m)", p.h, p.h * 1e-3)
            } else {
                "the start position must lie in the stroke".to_string()
            };
            return Err(range("H", p.h, &format!("[0, stroke = {}]", p.stroke), &why));
        }
        if p.t_ramp < 0.0 || p.t_ramp > p.t_move / 2.0 {
            return Err(range("t_ramp", p.t_ramp, &format!("[0, t_move/2 = {}]", p.t_move / 2.0), "the two valve ramps must not overlap"));
        }
        if p.t_end <= p.t_move {
            return Err(range("t_end", p.t_end, &format!("(t_move = {}, inf)", p.t_move), "the record must extend past the stop"));
        }
        if p.p_tank < -p.p_atm {
            return Err(range("p_tank", p.p_tank, &format!("[-p_atm = {}, inf)", -p.p_atm), "a gauge pressure cannot be below vacuum"));
        }
        let x_nominal = p.h + p.direction.sign() * p.speed * (p.t_move - p.t_ramp);
        if !(0.0..=p.stroke).contains(&x_nominal) {
            // A stop far outside the stroke is most often a speed in m/min or mm/s.
            let hint = match KEYS.iter().find(|k| k.key == "speed").map(|k| check_plausible(k, p.speed)) {
                Some(Err(ParamError::Implausible { hint, .. })) if !hint.is_empty() => format!(" (`speed` = {} m/s{hint})", p.speed),
                _ => String::new(),
            };
            return Err(ParamError::StopOutsideStroke { x_nominal, h: p.h, stroke: p.stroke, hint });
        }
        Ok(Cylinder::derive(p))
    }
}

/// The keys a check between keys involves, for pointing at the right line of a spec.
pub const CROSS_CHECKS: &[(&str, &[&str])] =
    &[("rod", &["rod", "bore"]), ("H", &["H", "stroke"]), ("t_ramp", &["t_ramp", "t_move"]), ("t_end", &["t_end", "t_move"]), ("p_tank", &["p_tank", "p_atm"])];

fn range(key: &str, value: f64, allowed: &str, why: &str) -> ParamError {
    ParamError::OutOfRange { key: key.to_string(), value, allowed: allowed.to_string(), why: why.to_string() }
}
