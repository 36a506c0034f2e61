"""The dataset contract, written out on the Python side (name, unit, kind), in column order.

Transcribed from `src/columns.rs` (OUTPUT_COLUMNS) and `src/model/params.rs` (KEYS), which are
authoritative; `test_contract_matches_columns_rs` re-reads those files so a drift shows up as a
failing test rather than a silent mismatch.

kind: "f64" float64, "u64" uint64, "bool", "dict" dictionary-encoded string, "str" plain string.
"""

RUN_COLUMNS: list[tuple[str, str, str]] = [
    ("run_id", "-", "u64"),
    # parameter keys (MODEL.md order)
    ("mass", "kg", "f64"),
    ("stroke", "m", "f64"),
    ("bore", "m", "f64"),
    ("rod", "m", "f64"),
    ("speed", "m/s", "f64"),
    ("H", "m", "f64"),
    ("direction", "-", "dict"),
    ("oil", "-", "dict"),
    ("k_delta", "-", "f64"),
    ("k_l", "-", "f64"),
    ("t_move", "s", "f64"),
    ("t_end", "s", "f64"),
    ("t_ramp", "s", "f64"),
    ("dead_length", "m", "f64"),
    ("p_back", "Pa", "f64"),
    ("bulk_modulus", "Pa", "f64"),
    ("density", "kg/m^3", "f64"),
    ("viscosity_cst", "cSt", "f64"),
    ("p_cav", "Pa", "f64"),
    ("g", "m/s^2", "f64"),
    # docs/MODEL.md (Model extensions) keys (every term off by default)
    ("air_fraction", "-", "f64"),
    ("polytropic_index", "-", "f64"),
    ("p_atm", "Pa", "f64"),
    ("wall_compliance", "1/Pa", "f64"),
    ("leak_internal", "m^3/(s*Pa)", "f64"),
    ("leak_external_lower", "m^3/(s*Pa)", "f64"),
    ("leak_external_upper", "m^3/(s*Pa)", "f64"),
    ("friction_coulomb", "N", "f64"),
    ("friction_pressure", "N/Pa", "f64"),
    ("friction_breakaway_ratio", "-", "f64"),
    ("friction_v_breakaway", "m/s", "f64"),
    ("friction_viscous", "N*s/m", "f64"),
    ("stop_stiffness", "N/m", "f64"),
    ("stop_damping", "N*s/m", "f64"),
    ("hold", "-", "dict"),
    ("vent_conductance", "m^3/(s*Pa)", "f64"),
    ("p_tank", "Pa", "f64"),
    # derived
    ("area_lower", "m^2", "f64"),
    ("area_upper", "m^2", "f64"),
    ("damping_c", "N*s/m", "f64"),
    ("r_b_lower", "Pa*s/m^3", "f64"),
    ("r_b_upper", "Pa*s/m^3", "f64"),
    ("x_nominal", "m", "f64"),
    ("k_hyd", "N/m", "f64"),
    ("f_n_lin", "Hz", "f64"),
    ("f_d_lin", "Hz", "f64"),
    ("zeta_lin", "-", "f64"),
    ("eig1_re", "1/s", "f64"),
    ("eig1_im", "rad/s", "f64"),
    ("eig2_re", "1/s", "f64"),
    ("eig2_im", "rad/s", "f64"),
    ("eig3_re", "1/s", "f64"),
    ("eig3_im", "rad/s", "f64"),
    # simulated
    ("x_stop", "m", "f64"),
    ("f_sim", "Hz", "f64"),
    ("zeta_sim", "-", "f64"),
    ("x_amplitude", "m", "f64"),
    ("x_center", "m", "f64"),
    ("position_error", "m", "f64"),
    ("t_settle", "s", "f64"),
    ("v_max", "m/s", "f64"),
    ("p_lower_max", "Pa", "f64"),
    ("p_lower_min", "Pa", "f64"),
    ("p_upper_max", "Pa", "f64"),
    ("p_upper_min", "Pa", "f64"),
    ("cavitation", "-", "bool"),
    ("status", "-", "dict"),
    ("message", "-", "str"),
    ("n_steps", "-", "u64"),
    ("n_rejected", "-", "u64"),
    ("n_rhs", "-", "u64"),
]

TIMESERIES_COLUMNS: list[tuple[str, str, str]] = [
    ("run_id", "-", "u64"),
    ("t", "s", "f64"),
    ("x", "m", "f64"),
    ("v", "m/s", "f64"),
    ("p_lower", "Pa", "f64"),
    ("p_upper", "Pa", "f64"),
]

FILE_METADATA_KEYS = (
    "hydrosweep.version",
    "hydrosweep.model_version",
    "hydrosweep.units",
    "hydrosweep.spec_toml",
    "hydrosweep.spec_sha256",
)

OILS = ("ISO VG32", "Skydrol LD-4", "Skydrol 500B-4")

# The paper's six cases, in figure order (Figs. 5-10).
PAPER_CASES = (("hoist", 0.0), ("hoist", 5.0), ("hoist", 8.0), ("lower", 10.0), ("lower", 5.0), ("lower", 2.0))
