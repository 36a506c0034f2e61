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

impl Record {
    /// The value of column `name`. Panics on an unknown column name: the names are the fixed
    /// list of [`columns`].
    pub fn cell(&self, name: &str) -> Cell<'_> {
        // The parameter keys, from the key table.
        match self.cylinder.inputs.get(name) {
            Some(KeyValue::Num(x)) => return Cell::F64(x),
            Some(KeyValue::Str(s)) => return Cell::Str(s),
            None => {}
        }
        let d = &self.cylinder.derived;
        let o = &self.output;
        let l = &o.linear;
        use Cell::*;
        match name {
            "run_id" => U64(self.run_id),
            "area_lower" => F64(d.area_lower),
            "area_upper" => F64(d.area_upper),
            "damping_c" => F64(d.damping_c),
            "r_b_lower" => F64(d.r_b_lower),
            "r_b_upper" => F64(d.r_b_upper),
            "x_nominal" => F64(d.x_nominal),
            "k_hyd" => F64(l.k_hyd),
            "f_n_lin" => F64(l.f_n_lin),
            "f_d_lin" => F64(l.f_d_lin),
            "zeta_lin" => F64(l.zeta_lin),
            "eig1_re" => F64(l.eig[0].re),
            "eig1_im" => F64(l.eig[0].im),
            "eig2_re" => F64(l.eig[1].re),
            "eig2_im" => F64(l.eig[1].im),
            "eig3_re" => F64(l.eig[2].re),
            "eig3_im" => F64(l.eig[2].im),
            "x_stop" => F64(o.x_stop),
            "f_sim" => F64(o.f_sim),
            "zeta_sim" => F64(o.zeta_sim),
            "x_amplitude" => F64(o.x_amplitude),
            "x_center" => F64(o.x_center),
            "position_error" => F64(o.position_error),
            "t_settle" => F64(o.t_settle),
            "v_max" => F64(o.v_max),
            "p_lower_max" => F64(o.p_lower_max),
            "p_lower_min" => F64(o.p_lower_min),
            "p_upper_max" => F64(o.p_upper_max),
            "p_upper_min" => F64(o.p_upper_min),
            "cavitation" => Bool(o.cavitation),
            "status" => Str(o.status.as_str()),
            "message" => Str(&o.message),
            "n_steps" => U64(o.stats.n_steps),
            "n_rejected" => U64(o.stats.n_rejected),
            "n_rhs" => U64(o.stats.n_rhs),
            other => panic!("unknown output column {other}"),
        }
    }
}

/// The JSON map from column name to unit, as stored in the dataset's file-level metadata.
pub fn units_json() -> String {
    let map: serde_json::Map<String, serde_json::Value> =
        columns().iter().map(|c| (c.name.to_string(), serde_json::Value::String(c.unit.to_string()))).collect();
    serde_json::Value::Object(map).to_string()
}
