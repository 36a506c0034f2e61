//! User-facing parameters: the MODEL.md key table, overrides by key, and validation.
//!
//! [`Params`] holds what a user may set (every key of the MODEL.md parameter table).
//! [`Params::resolve`] validates it against an [`OilCatalog`] and returns a
//! [`Cylinder`](super::Cylinder): the checked, fully numeric case with its derived quantities.

use super::oil::{Oil, OilCatalog};
use super::{Cylinder, Inputs};
use crate::error::ParamError;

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
    pub fn as_str(self) -> &'static str {
        match self {
            Direction::Hoist => "hoist",
            Direction::Lower => "lower",
        }
    }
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

/// What kind of value a key takes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum KeyKind {
    Number,
    Direction,
    Oil,
}

/// One row of the MODEL.md parameter table.
#[derive(Debug, Clone, Copy)]
pub struct KeySpec {
    pub key: &'static str,
    pub unit: &'static str,
    pub kind: KeyKind,
    pub meaning: &'static str,
}

const fn num(key: &'static str, unit: &'static str, meaning: &'static str) -> KeySpec {
    KeySpec { key, unit, kind: KeyKind::Number, meaning }
}

/// Every parameter key, in MODEL.md order.
pub const KEYS: &[KeySpec] = &[
    num("mass", "kg", "equivalent mass: piston, rod, load"),
    num("stroke", "m", "cylinder stroke"),
    num("bore", "m", "cylinder bore diameter"),
    num("rod", "m", "piston rod diameter"),
    num("speed", "m/s", "hoisting/lowering speed"),
    num("H", "m", "start position: piston distance from the lower bottom"),
    KeySpec { key: "direction", unit: "-", kind: KeyKind::Direction, meaning: "hoist (s=+1) or lower (s=-1)" },
    KeySpec { key: "oil", unit: "-", kind: KeyKind::Oil, meaning: "a named oil (built in or user-defined)" },
    num("k_delta", "-", "bore over annular gap, d/delta (Eq. 12)"),
    num("k_l", "-", "piston length over bore, l/d (Eq. 12)"),
    num("t_move", "s", "time at which the valve closes"),
    num("t_end", "s", "end of the simulated record"),
    num("t_ramp", "s", "valve ramp time at start and at stop (0 = step)"),
    num("dead_length", "m", "dead volume of each chamber as a length of its own area"),
    num("p_back", "Pa", "initial (gauge) pressure of the upper, rod-side chamber"),
    num("bulk_modulus", "Pa", "effective bulk modulus (overrides the oil's)"),
    num("density", "kg/m^3", "oil density (overrides the oil's)"),
    num("viscosity_cst", "cSt", "kinematic viscosity (overrides the oil's)"),
    num("p_cav", "Pa", "a chamber pressure below this flags cavitation"),
    num("g", "m/s^2", "gravity"),
];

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

/// A value given to a key: from the CLI (`--set key=value`) or a TOML spec.
#[derive(Debug, Clone, PartialEq)]
pub enum Value {
    Num(f64),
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

/// The parameters of one run, as MODEL.md lists them. `None` in `bulk_modulus`, `density` or
/// `viscosity_cst` means "from the oil".
#[derive(Debug, Clone, PartialEq)]
pub struct Params {
    pub mass: f64,
    pub stroke: f64,
    pub bore: f64,
    pub rod: f64,
    pub speed: f64,
    pub h: Option<f64>,
    pub direction: Option<Direction>,
    pub oil: String,
    pub k_delta: f64,
    pub k_l: f64,
    pub t_move: f64,
    pub t_end: f64,
    pub t_ramp: f64,
    pub dead_length: f64,
    pub p_back: f64,
    pub bulk_modulus: Option<f64>,
    pub density: Option<f64>,
    pub viscosity_cst: Option<f64>,
    pub p_cav: f64,
    pub g: f64,
}

impl Default for Params {
    /// The MODEL.md defaults (Table 1 of the paper). `H` and `direction` are required and unset.
    fn default() -> Self {
        Params {
            mass: 50010.0,
            stroke: 10.0,
            bore: 0.3,
            rod: 0.2,
            speed: 2.0 / 60.0,
            h: None,
            direction: None,
            oil: "ISO VG32".to_string(),
            k_delta: 2.0e4,
            k_l: 1.0,
            t_move: 5.0,
            t_end: 15.0,
            t_ramp: 0.0,
            dead_length: 0.05,
            p_back: 1.0e6,
            bulk_modulus: None,
            density: None,
            viscosity_cst: None,
            p_cav: -1.0e5,
            g: 9.81,
        }
    }
}

impl Params {
    /// Defaults with the two required keys set.
    pub fn new(h: f64, direction: Direction) -> Self {
        Params { h: Some(h), direction: Some(direction), ..Params::default() }
    }

    /// Set one key. Numbers must be finite; strings go to `direction` and `oil`.
    pub fn set(&mut self, key: &str, value: Value) -> Result<(), ParamError> {
        let spec = key_spec(key)?;
        match (spec.kind, value) {
            (KeyKind::Number, Value::Num(x)) => {
                if !x.is_finite() {
                    return Err(ParamError::NonFinite { key: key.to_string(), value: x });
                }
                *self.number_slot(spec.key) = x;
                Ok(())
            }
            (KeyKind::Direction, Value::Str(s)) => {
                self.direction = Some(Direction::parse(&s)?);
                Ok(())
            }
            (KeyKind::Oil, Value::Str(s)) => {
                self.oil = s;
                Ok(())
            }
            (kind, v) => Err(ParamError::WrongType {
                key: key.to_string(),
                value: v.to_string(),
                expected: match kind {
                    KeyKind::Number => "a number",
                    KeyKind::Direction => "a string, \"hoist\" or \"lower\"",
                    KeyKind::Oil => "a string naming an oil",
                },
            }),
        }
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

    /// The storage of a numeric key. Optional ones (`H`, oil overrides) are filled in.
    fn number_slot(&mut self, key: &str) -> &mut f64 {
        match key {
            "mass" => &mut self.mass,
            "stroke" => &mut self.stroke,
            "bore" => &mut self.bore,
            "rod" => &mut self.rod,
            "speed" => &mut self.speed,
            "H" => self.h.insert(0.0),
            "k_delta" => &mut self.k_delta,
            "k_l" => &mut self.k_l,
            "t_move" => &mut self.t_move,
            "t_end" => &mut self.t_end,
            "t_ramp" => &mut self.t_ramp,
            "dead_length" => &mut self.dead_length,
            "p_back" => &mut self.p_back,
            "bulk_modulus" => self.bulk_modulus.insert(0.0),
            "density" => self.density.insert(0.0),
            "viscosity_cst" => self.viscosity_cst.insert(0.0),
            "p_cav" => &mut self.p_cav,
            "g" => &mut self.g,
            other => unreachable!("number_slot called with non-numeric key {other}"),
        }
    }

    /// Validate and resolve into a [`Cylinder`]: oil properties filled in, derived quantities
    /// computed. Every check of MODEL.md and issue #2 is here, so a `Cylinder` is always sound.
    pub fn resolve(&self, oils: &OilCatalog) -> Result<Cylinder, ParamError> {
        let h = self.h.ok_or(ParamError::Missing { key: "H" })?;
        let direction = self.direction.ok_or(ParamError::Missing { key: "direction" })?;
        let oil: &Oil = oils.get(&self.oil)?;
        let bulk_modulus = self.bulk_modulus.unwrap_or(oil.bulk_modulus);
        let density = self.density.unwrap_or(oil.density);
        let viscosity_cst = self.viscosity_cst.unwrap_or(oil.viscosity_cst);

        let all = [
            ("mass", self.mass),
            ("stroke", self.stroke),
            ("bore", self.bore),
            ("rod", self.rod),
            ("speed", self.speed),
            ("H", h),
            ("k_delta", self.k_delta),
            ("k_l", self.k_l),
            ("t_move", self.t_move),
            ("t_end", self.t_end),
            ("t_ramp", self.t_ramp),
            ("dead_length", self.dead_length),
            ("p_back", self.p_back),
            ("bulk_modulus", bulk_modulus),
            ("density", density),
            ("viscosity_cst", viscosity_cst),
            ("p_cav", self.p_cav),
            ("g", self.g),
        ];
        for (key, value) in all {
            if !value.is_finite() {
                return Err(ParamError::NonFinite { key: key.into(), value });
            }
        }
        // Sizes, mass, speed, moduli, viscosity, geometry ratios and times must be > 0.
        for (key, value) in [
            ("mass", self.mass),
            ("stroke", self.stroke),
            ("bore", self.bore),
            ("rod", self.rod),
            ("speed", self.speed),
            ("k_delta", self.k_delta),
            ("k_l", self.k_l),
            ("t_move", self.t_move),
            ("dead_length", self.dead_length),
            ("bulk_modulus", bulk_modulus),
            ("density", density),
            ("viscosity_cst", viscosity_cst),
            ("g", self.g),
        ] {
            if value <= 0.0 {
                return Err(range(key, value, "(0, inf)", "must be positive"));
            }
        }
        if self.rod >= self.bore {
            return Err(range("rod", self.rod, &format!("(0, bore = {})", self.bore), "the rod must be thinner than the bore"));
        }
        if !(0.0..=self.stroke).contains(&h) {
            return Err(range("H", h, &format!("[0, stroke = {}]", self.stroke), "the start position must lie in the stroke"));
        }
        if self.t_ramp < 0.0 || self.t_ramp > self.t_move / 2.0 {
            return Err(range("t_ramp", self.t_ramp, &format!("[0, t_move/2 = {}]", self.t_move / 2.0), "the two valve ramps must not overlap"));
        }
        if self.t_end <= self.t_move {
            return Err(range("t_end", self.t_end, &format!("(t_move = {}, inf)", self.t_move), "the record must extend past the stop"));
        }
        // p_back is a gauge pressure: it cannot be below vacuum.
        if self.p_back < -101_325.0 {
            return Err(range("p_back", self.p_back, "[-101325, inf)", "a gauge pressure cannot be below vacuum"));
        }
        let x_nominal = h + direction.sign() * self.speed * (self.t_move - self.t_ramp);
        if !(0.0..=self.stroke).contains(&x_nominal) {
            return Err(ParamError::StopOutsideStroke { x_nominal, h, stroke: self.stroke });
        }
        Ok(Cylinder::derive(Inputs {
            mass: self.mass,
            stroke: self.stroke,
            bore: self.bore,
            rod: self.rod,
            speed: self.speed,
            h,
            direction,
            oil: oil.name.clone(),
            k_delta: self.k_delta,
            k_l: self.k_l,
            t_move: self.t_move,
            t_end: self.t_end,
            t_ramp: self.t_ramp,
            dead_length: self.dead_length,
            p_back: self.p_back,
            bulk_modulus,
            density,
            viscosity_cst,
            p_cav: self.p_cav,
            g: self.g,
        }))
    }
}

fn range(key: &str, value: f64, allowed: &str, why: &str) -> ParamError {
    ParamError::OutOfRange { key: key.to_string(), value, allowed: allowed.to_string(), why: why.to_string() }
}
