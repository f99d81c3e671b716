//! A **stand-in** reduced model for tests and benchmarks, not a fitted one: `genu reduce` (the
//! host fitting from the full gait2392 model) replaces it for real use.
//!
//! - **Strengths** are the sums of gait2392's `max_isometric_force` over each group's member
//!   muscles (right side, `gait2392_thelen2003muscle.osim` of the shared data; Delp et al. 1990
//!   scaled as in that model).
//! - **Lines of action** are simple geometry, not fitted: a fixed tibial point per group (near
//!   the insertion, or the point where the path crosses the joint line for the gastrocnemii) and
//!   a sagittal direction interpolated linearly between 0° and 90° of flexion (the model
//!   normalises it), chosen to give textbook moment arms: patellar tendon ≈ 4.7 cm at
//!   extension and 3 cm at 90°, hamstrings 2.5–4 cm, gastrocnemii 2–3 cm, the ITB an extensor in
//!   extension and a flexor past ≈ 45°. Medial and lateral groups sit ±25–40 mm from the
//!   midline, so they also carry frontal-plane moment.
//!
//! No group-force prior, activations bounded by 1 (the format-1 objective).
//!
//! Right knee, tibia frame (X anterior, Y proximal, Z lateral), metres.

use core::f32::consts::FRAC_PI_2;

use super::{
    DEFAULT_CONTACT_WEIGHT, MuscleGroup, PRIOR_TERMS, ReducedModel, UNCALIBRATED_MAX,
    UNCALIBRATED_MIN,
};
use crate::config::{CalibrationTrials, DeviceConfig, Limits};
use crate::contact::{Cubic, LCP, PointPath};

/// Number of groups of the stand-in (the default group set of the issue, with the medial
/// hamstrings split into semimembranosus and semitendinosus).
pub const GROUPS: usize = 10;

/// Names of the stand-in's groups, in variable order.
pub const GROUP_NAMES: [&str; GROUPS] = [
    "vasti",
    "rectus_femoris",
    "semimembranosus",
    "semitendinosus",
    "biceps_femoris_long",
    "biceps_femoris_short",
    "gastrocnemius_medial",
    "gastrocnemius_lateral",
    "tfl_itb",
    "sartorius_gracilis",
];

/// Indices of the extensors (through the patellar tendon).
pub const EXTENSORS: [usize; 2] = [0, 1];
/// Indices of the groups that flex the knee at every angle.
pub const FLEXORS: [usize; 7] = [2, 3, 4, 5, 6, 7, 9];

/// `d0 + (d90 − d0) θ / (π/2)`, one linear cubic per axis.
const fn linear(d0: [f32; 3], d90: [f32; 3]) -> PointPath {
    const fn slope(a: f32, b: f32) -> f32 {
        (b - a) / FRAC_PI_2
    }
    PointPath {
        x: Cubic::new(d0[0], slope(d0[0], d90[0]), 0.0, 0.0),
        y: Cubic::new(d0[1], slope(d0[1], d90[1]), 0.0, 0.0),
        z: Cubic::new(d0[2], slope(d0[2], d90[2]), 0.0, 0.0),
    }
}

const fn group(f_max_n: f32, point_m: [f32; 3], d0: [f32; 3], d90: [f32; 3]) -> MuscleGroup {
    MuscleGroup {
        f_max_n,
        direction: linear(d0, d90),
        tibial_point_m: PointPath::fixed(point_m),
        prior_n: [0.0; PRIOR_TERMS],
    }
}

/// Patellar tendon insertion (tibial tuberosity) and its direction at 0° and 90°.
const TUBEROSITY_M: [f32; 3] = [0.030, -0.060, 0.0];
const PATELLAR_0: [f32; 3] = [0.30, 0.95, 0.0];
const PATELLAR_90: [f32; 3] = [0.0, 1.0, 0.0];
/// Hamstring lines: nearly proximal in extension, posterior-proximal at 90°.
const HAMSTRING_0: [f32; 3] = [-0.15, 0.99, 0.0];
const HAMSTRING_90: [f32; 3] = [-0.80, 0.60, 0.0];
/// Gastrocnemius lines at the joint line.
const GASTROC_0: [f32; 3] = [0.0, 1.0, 0.0];
const GASTROC_90: [f32; 3] = [-0.50, 0.87, 0.0];

/// The stand-in model (see the module docs) for a subject of body weight `body_weight_n`.
pub const fn model(body_weight_n: f32) -> ReducedModel<GROUPS> {
    ReducedModel {
        groups: [
            // vas_med 1294 + vas_int 1365 + vas_lat 1871
            group(4530.0, TUBEROSITY_M, PATELLAR_0, PATELLAR_90),
            // rect_fem
            group(1169.0, TUBEROSITY_M, PATELLAR_0, PATELLAR_90),
            // semimem: posteromedial tibia
            group(1288.0, [-0.020, -0.030, -0.030], HAMSTRING_0, HAMSTRING_90),
            // semiten: pes anserinus
            group(
                410.0,
                [-0.010, -0.070, -0.030],
                [-0.35, 0.94, 0.0],
                [-0.90, 0.44, 0.0],
            ),
            // bifemlh: fibular head
            group(896.0, [-0.025, -0.040, 0.040], HAMSTRING_0, HAMSTRING_90),
            // bifemsh: fibular head
            group(
                804.0,
                [-0.025, -0.040, 0.040],
                [-0.25, 0.97, 0.0],
                [-0.85, 0.53, 0.0],
            ),
            // med_gas: medial condyle crossing
            group(1558.0, [-0.020, -0.020, -0.025], GASTROC_0, GASTROC_90),
            // lat_gas
            group(683.0, [-0.020, -0.020, 0.025], GASTROC_0, GASTROC_90),
            // tfl through the ITB to Gerdy's tubercle
            group(
                233.0,
                [0.015, -0.040, 0.040],
                [0.10, 0.99, 0.0],
                [-0.60, 0.80, 0.0],
            ),
            // sar 156 + grac 162: pes anserinus
            group(
                318.0,
                [0.005, -0.070, -0.030],
                [-0.30, 0.95, 0.0],
                [-0.85, 0.53, 0.0],
            ),
        ],
        body_weight_n,
        contact_weight: DEFAULT_CONTACT_WEIGHT,
        activation_max: 1.0,
        load_min: UNCALIBRATED_MIN,
        load_max: UNCALIBRATED_MAX,
    }
}

/// A complete stand-in configuration: the generic [`LCP`] trajectory, [`model`] and
/// [`Limits::DEFAULT`], `config_version` 1.
pub const fn config(body_weight_n: f32) -> DeviceConfig<GROUPS> {
    DeviceConfig {
        config_version: 1,
        trajectory: LCP,
        model: model(body_weight_n),
        limits: Limits::DEFAULT,
        calibration: CalibrationTrials::NONE,
    }
}
