//! Hydraulic oils: the three of the paper's Table 2, plus any the user defines by name.

use super::error::ParamError;

/// An oil's properties.
#[derive(Debug, Clone, PartialEq)]
pub struct Oil {
    /// Its name, as specs and the `oil` key use it.
    pub name: String,
    /// ρ, kg/m³.
    pub density: f64,
    /// ν, cSt (1 cSt = 1e-6 m²/s).
    pub viscosity_cst: f64,
    /// E, Pa.
    pub bulk_modulus: f64,
}

/// Table 2 of the paper (MODEL.md), names exact: (name, density kg/m³, viscosity cSt, bulk modulus Pa).
pub const BUILTIN_OILS: [(&str, f64, f64, f64); 3] = [
    ("ISO VG32", 844.4, 15.9869, 1_266_530_000.0),
    ("Skydrol LD-4", 961.873, 7.12831, 1_242_850_000.0),
    ("Skydrol 500B-4", 1016.6, 6.95191, 1_331_860_000.0),
];

/// The oils a run may name: the built-in ones and user-defined ones, in definition order.
#[derive(Debug, Clone)]
pub struct OilCatalog {
    oils: Vec<Oil>,
}

impl Default for OilCatalog {
    fn default() -> Self {
        OilCatalog {
            oils: BUILTIN_OILS
                .iter()
                .map(|&(name, density, viscosity_cst, bulk_modulus)| Oil {
                    name: name.to_string(),
                    density,
                    viscosity_cst,
                    bulk_modulus,
                })
                .collect(),
        }
    }
}

impl OilCatalog {
    /// Define (or redefine) an oil. Its properties must be finite and positive.
    pub fn define(&mut self, oil: Oil) -> Result<(), ParamError> {
        for (key, value) in [
            ("density", oil.density),
            ("viscosity_cst", oil.viscosity_cst),
            ("bulk_modulus", oil.bulk_modulus),
        ] {
            if !value.is_finite() {
                return Err(ParamError::NonFinite { key: format!("oils.{}.{key}", oil.name), value });
            }
            if value <= 0.0 {
                return Err(ParamError::OutOfRange {
                    key: format!("oils.{}.{key}", oil.name),
                    value,
                    allowed: "(0, inf)".into(),
                    why: "oil properties must be positive".into(),
                });
            }
        }
        match self.oils.iter_mut().find(|o| o.name == oil.name) {
            Some(slot) => *slot = oil,
            None => self.oils.push(oil),
        }
        Ok(())
    }

    /// Find an oil by exact name; an unknown name lists the known ones.
    pub fn get(&self, name: &str) -> Result<&Oil, ParamError> {
        self.oils.iter().find(|o| o.name == name).ok_or_else(|| ParamError::UnknownOil {
            name: name.to_string(),
            known: self.names().map(str::to_string).collect(),
        })
    }

    /// The names of the known oils, in definition order.
    pub fn names(&self) -> impl Iterator<Item = &str> {
        self.oils.iter().map(|o| o.name.as_str())
    }

    /// The known oils, in definition order.
    pub fn iter(&self) -> impl Iterator<Item = &Oil> {
        self.oils.iter()
    }
}
