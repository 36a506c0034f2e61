//! The output columns of one run (MODEL.md, "Output columns of one run"), defined once: name,
//! unit, type and how to read the value from a [`Record`]. The `case` table and JSON, and the
//! Parquet dataset, are all written from this list.

use crate::model::{Cylinder, KeyValue, KEYS};
use crate::simulate::RunOutput;

/// The type of a column.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ColType {
    /// Float64.
    F64,
    /// Boolean.
    Bool,
    /// UInt64 (counts and the run id).
    U64,
    /// Dictionary-encoded string.
    Dict,
    /// Plain string.
    Str,
}

/// One output column.
#[derive(Debug, Clone, Copy)]
pub struct Column {
    /// Column name.
    pub name: &'static str,
    /// SI unit (`-` for none).
    pub unit: &'static str,
    /// Arrow type.
    pub ty: ColType,
}

/// One value.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Cell<'a> {
    /// A float.
    F64(f64),
    /// A boolean.
    Bool(bool),
    /// A count or id.
    U64(u64),
    /// A string.
    Str(&'a str),
}

/// A finished run: its id, its case, and what was measured.
#[derive(Debug, Clone)]
pub struct Record {
    /// The run id in the plan.
    pub run_id: u64,
    /// The case.
    pub cylinder: Cylinder,
    /// What was simulated.
    pub output: RunOutput,
}

const fn col(name: &'static str, unit: &'static str, ty: ColType) -> Column {
    Column { name, unit, ty }
}

/// Derived and simulated columns, after `run_id` and the parameter keys.
const OUTPUT_COLUMNS: &[Column] = &[
    col("area_lower", "m^2", ColType::F64),
    col("area_upper", "m^2", ColType::F64),
    col("damping_c", "N*s/m", ColType::F64),
    col("r_b_lower", "Pa*s/m^3", ColType::F64),
    col("r_b_upper", "Pa*s/m^3", ColType::F64),
    col("x_nominal", "m", ColType::F64),
    col("k_hyd", "N/m", ColType::F64),
    col("f_n_lin", "Hz", ColType::F64),
    col("f_d_lin", "Hz", ColType::F64),
    col("zeta_lin", "-", ColType::F64),
    col("eig1_re", "1/s", ColType::F64),
    col("eig1_im", "rad/s", ColType::F64),
    col("eig2_re", "1/s", ColType::F64),
    col("eig2_im", "rad/s", ColType::F64),
    col("eig3_re", "1/s", ColType::F64),
    col("eig3_im", "rad/s", ColType::F64),
    col("x_stop", "m", ColType::F64),
    col("f_sim", "Hz", ColType::F64),
    col("zeta_sim", "-", ColType::F64),
    col("x_amplitude", "m", ColType::F64),
    col("x_center", "m", ColType::F64),
    col("position_error", "m", ColType::F64),
    col("t_settle", "s", ColType::F64),
    col("v_max", "m/s", ColType::F64),
    col("p_lower_max", "Pa", ColType::F64),
    col("p_lower_min", "Pa", ColType::F64),
    col("p_upper_max", "Pa", ColType::F64),
    col("p_upper_min", "Pa", ColType::F64),
    col("cavitation", "-", ColType::Bool),
    col("status", "-", ColType::Dict),
    col("message", "-", ColType::Str),
    col("n_steps", "-", ColType::U64),
    col("n_rejected", "-", ColType::U64),
    col("n_rhs", "-", ColType::U64),
];

/// Every output column, in order: `run_id`, the MODEL.md parameter keys, derived, simulated.
pub fn columns() -> &'static [Column] {
    static ALL: std::sync::OnceLock<Vec<Column>> = std::sync::OnceLock::new();
    ALL.get_or_init(|| {
        let mut v = vec![col("run_id", "-", ColType::U64)];
        for k in KEYS {
            let ty = match k.kind {
                crate::model::KeyKind::Number => ColType::F64,
                _ => ColType::Dict,
            };
            v.push(col(k.key, k.unit, ty));
        }
        v.extend_from_slice(OUTPUT_COLUMNS);
        v
    })
}

/// The columns a `[criteria]` limit may name: every Float64 derived or simulated output column,
/// and `resonance_margin` (written when the spec has `[resonance]` bands).
pub fn criterion_columns() -> Vec<&'static str> {
    let mut v: Vec<&'static str> = OUTPUT_COLUMNS.iter().filter(|c| c.ty == ColType::F64).map(|c| c.name).collect();
    v.push("resonance_margin");
    v
}

/// How to read one column of a [`Record`], looked up once per column by [`Record::getter`]
/// (a dataset part reads each column of thousands of records: no name is matched per cell).
#[derive(Clone, Copy)]
pub enum Getter {
    /// A parameter key of the key table.
    Input(crate::model::params::InputAccessor),
    /// A derived or simulated column.
    Output(for<'a> fn(&'a Record) -> Cell<'a>),
}

impl Record {
    /// The reader of column `name`. Panics on an unknown column name: the names are the fixed
    /// list of [`columns`].
    pub fn getter(name: &str) -> Getter {
        // The parameter keys, from the key table.
        if let Some(f) = crate::model::Inputs::accessor(name) {
            return Getter::Input(f);
        }
        use Cell::*;
        Getter::Output(match name {
            "run_id" => |r: &Record| U64(r.run_id),
            "area_lower" => |r: &Record| F64(r.cylinder.derived.area_lower),
            "area_upper" => |r: &Record| F64(r.cylinder.derived.area_upper),
            "damping_c" => |r: &Record| F64(r.cylinder.derived.damping_c),
            "r_b_lower" => |r: &Record| F64(r.cylinder.derived.r_b_lower),
            "r_b_upper" => |r: &Record| F64(r.cylinder.derived.r_b_upper),
            "x_nominal" => |r: &Record| F64(r.cylinder.derived.x_nominal),
            "k_hyd" => |r: &Record| F64(r.output.linear.k_hyd),
            "f_n_lin" => |r: &Record| F64(r.output.linear.f_n_lin),
            "f_d_lin" => |r: &Record| F64(r.output.linear.f_d_lin),
            "zeta_lin" => |r: &Record| F64(r.output.linear.zeta_lin),
            "eig1_re" => |r: &Record| F64(r.output.linear.eig[0].re),
            "eig1_im" => |r: &Record| F64(r.output.linear.eig[0].im),
            "eig2_re" => |r: &Record| F64(r.output.linear.eig[1].re),
            "eig2_im" => |r: &Record| F64(r.output.linear.eig[1].im),
            "eig3_re" => |r: &Record| F64(r.output.linear.eig[2].re),
            "eig3_im" => |r: &Record| F64(r.output.linear.eig[2].im),
            "x_stop" => |r: &Record| F64(r.output.x_stop),
            "f_sim" => |r: &Record| F64(r.output.f_sim),
            "zeta_sim" => |r: &Record| F64(r.output.zeta_sim),
            "x_amplitude" => |r: &Record| F64(r.output.x_amplitude),
            "x_center" => |r: &Record| F64(r.output.x_center),
            "position_error" => |r: &Record| F64(r.output.position_error),
            "t_settle" => |r: &Record| F64(r.output.t_settle),
            "v_max" => |r: &Record| F64(r.output.v_max),
            "p_lower_max" => |r: &Record| F64(r.output.p_lower_max),
            "p_lower_min" => |r: &Record| F64(r.output.p_lower_min),
            "p_upper_max" => |r: &Record| F64(r.output.p_upper_max),
            "p_upper_min" => |r: &Record| F64(r.output.p_upper_min),
            "cavitation" => |r: &Record| Bool(r.output.cavitation),
            "status" => |r: &Record| Str(r.output.status.as_str()),
            "message" => |r: &Record| Str(&r.output.message),
            "n_steps" => |r: &Record| U64(r.output.stats.n_steps),
            "n_rejected" => |r: &Record| U64(r.output.stats.n_rejected),
            "n_rhs" => |r: &Record| U64(r.output.stats.n_rhs),
            other => panic!("unknown output column {other}"),
        })
    }

    /// The value of the column read by `g` ([`Record::getter`]).
    #[inline]
    pub fn get(&self, g: Getter) -> Cell<'_> {
        match g {
            Getter::Input(f) => match f(&self.cylinder.inputs) {
                KeyValue::Num(x) => Cell::F64(x),
                KeyValue::Str(s) => Cell::Str(s),
            },
            Getter::Output(f) => f(self),
        }
    }

    /// The value of column `name`. Panics on an unknown column name: the names are the fixed
    /// list of [`columns`].
    pub fn cell(&self, name: &str) -> Cell<'_> {
        self.get(Record::getter(name))
    }
}

/// The JSON map from column name to unit, as stored in the dataset's file-level metadata.
pub fn units_json() -> String {
    let map: serde_json::Map<String, serde_json::Value> =
        columns().iter().map(|c| (c.name.to_string(), serde_json::Value::String(c.unit.to_string()))).collect();
    serde_json::Value::Object(map).to_string()
}
