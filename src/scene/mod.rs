//! Scene files (RON): the schema, its checks, and errors that name the file, the place and the
//! fix. Field-by-field documentation with units is in `scenes/README.md`.

pub mod check_report;
pub mod checks;
pub mod edit;
pub mod element_tools;
pub mod energy_section;
pub mod fracture_section;
pub mod heat_section;
pub mod load;
pub mod material_file;
pub mod mesh_io;
pub mod packing_file;
pub mod setup;
pub mod specimen_slots;
pub mod supports_section;
pub mod tool_build;
pub mod tool_frame;
pub mod tool_material;
pub mod tool_shapes;
pub mod wear_section;

use std::collections::BTreeMap;
use std::fmt;
use std::path::{Path, PathBuf};

use glam::DVec3;
use serde::{Deserialize, Serialize};

use rockcut_systems::packing::{Axis, PackingKind, Region};
use rockcut_systems::params::{Damping, Dimension, Material};

/// A number that must be > 0.
#[derive(Clone, Copy, Debug, PartialEq, Deserialize)]
#[serde(try_from = "f64")]
pub struct Positive(pub f64);

impl TryFrom<f64> for Positive {
    type Error = String;
    fn try_from(v: f64) -> Result<Self, String> {
        if v.is_finite() && v > 0.0 {
            Ok(Self(v))
        } else {
            Err(format!(
                "{v} must be a finite number greater than 0; give it in SI units (m, Pa, N/m, kg/m³)"
            ))
        }
    }
}

/// A number that must be ≥ 0.
#[derive(Clone, Copy, Debug, Default, PartialEq, Deserialize)]
#[serde(try_from = "f64")]
pub struct NonNegative(pub f64);

impl TryFrom<f64> for NonNegative {
    type Error = String;
    fn try_from(v: f64) -> Result<Self, String> {
        if v.is_finite() && v >= 0.0 {
            Ok(Self(v))
        } else {
            Err(format!(
                "{v} must be a finite number of at least 0; give it in SI units"
            ))
        }
    }
}

/// A number in [0, 1).
#[derive(Clone, Copy, Debug, PartialEq, Deserialize)]
#[serde(try_from = "f64")]
pub struct Fraction(pub f64);

impl TryFrom<f64> for Fraction {
    type Error = String;
    fn try_from(v: f64) -> Result<Self, String> {
        if (0.0..1.0).contains(&v) {
            Ok(Self(v))
        } else {
            Err(format!(
                "{v} must lie in [0, 1): it is a fraction (0.3 is 30 %), not a percentage"
            ))
        }
    }
}

/// The checked numbers serialise as the number they hold, as a file gives it.
macro_rules! serialize_as_number {
    ($($t:ty),*) => {$(
        impl Serialize for $t {
            fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
                s.serialize_f64(self.0)
            }
        }
    )*};
}
serialize_as_number!(
    Positive,
    NonNegative,
    Fraction,
    UnitFraction,
    Restitution,
    BondRadiusRatio
);

/// A number in [0, 1].
#[derive(Clone, Copy, Debug, PartialEq, Deserialize)]
#[serde(try_from = "f64")]
pub struct UnitFraction(pub f64);

impl TryFrom<f64> for UnitFraction {
    type Error = String;
    fn try_from(v: f64) -> Result<Self, String> {
        if (0.0..=1.0).contains(&v) {
            Ok(Self(v))
        } else {
            Err(format!(
                "{v} must lie in [0, 1]: it is a fraction (0.3 is 30 %), not a percentage"
            ))
        }
    }
}

/// The whole scene.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Scene {
    pub name: String,
    pub dimension: Dimension,
    #[serde(default)]
    pub materials: BTreeMap<String, MaterialSpec>,
    /// Materials read from rock material files (paths relative to the scene file's folder):
    /// name → file. Their micro parameters join `materials` under that name.
    #[serde(default)]
    pub material_files: BTreeMap<String, String>,
    #[serde(default = "default_damping")]
    pub damping: DampingSpec,
    #[serde(default)]
    pub gravity: DVec3,
    pub specimens: Vec<SpecimenSpec>,
    #[serde(default)]
    pub walls: Vec<WallSpec>,
    #[serde(default)]
    pub tools: Vec<ToolSpec>,
    /// Particles held fixed or moved at a prescribed velocity (absent: none); see
    /// `supports_section`.
    #[serde(default)]
    pub supports: Vec<crate::scene::supports_section::SupportSpec>,
    pub time: TimeSpec,
    #[serde(default)]
    pub output: OutputSpec,
    /// The physics sections (`heat`, `wear`, `energy`, …; absent: off), each read by its
    /// physics in the registry of `crate::physics`.
    #[serde(skip)]
    pub sections: crate::physics::sections::Sections,
    /// Measured values to compare the run with (a rig test, the paper), shown beside the
    /// report's figures; absent: none.
    #[serde(default)]
    pub reference: Option<Reference>,
}

impl Scene {
    /// The scene's physics section `T`, where it has one.
    pub fn section<T: crate::physics::sections::SceneSection>(&self) -> Option<&T> {
        self.sections.get::<T>()
    }
}

/// What a run is compared with in its report: the figures of a rig test or a paper.
#[derive(Clone, Debug, Deserialize, serde::Serialize)]
#[serde(deny_unknown_fields)]
pub struct Reference {
    /// Where the values come from, e.g. "paper section 7, Fig. 11c".
    pub source: String,
    /// Mean cutting force on the tool (N; 2D per m of thickness unless `note` says otherwise).
    #[serde(default)]
    pub cutting_force_n: Option<f64>,
    /// Mean normal (thrust) force on the tool (N).
    #[serde(default)]
    pub normal_force_n: Option<f64>,
    /// Mean side force on the tool (N).
    #[serde(default)]
    pub side_force_n: Option<f64>,
    /// 2D: the width (m) a per-metre force is multiplied by to compare it with the reference
    /// forces, e.g. the spacing between cuts (paper section 7).
    #[serde(default)]
    pub width_m: Option<f64>,
    /// Range of the peak tool surface temperature (°C).
    #[serde(default)]
    pub tool_peak_c: Option<(f64, f64)>,
    /// Range of the worn volume per metre of cut at real time (m³/m), e.g. a disc-wear
    /// model's estimate.
    #[serde(default)]
    pub worn_volume_per_m_m3: Option<(f64, f64)>,
    /// What the reference says about where the tool wears, e.g. the paper's Fig. 16.
    #[serde(default)]
    pub wear_pattern: Option<String>,
    /// How the values are read (units, assumptions).
    #[serde(default)]
    pub note: Option<String>,
}

/// Micro parameters (paper section 6). In 2D the stiffnesses and strengths are per metre of
/// the discs' unit thickness.
#[derive(Clone, Copy, Debug, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct MaterialSpec {
    /// kg/m³
    pub density: Positive,
    /// Normal bond and contact stiffness (N/m; 2D: N/m per m of thickness, Pa).
    pub kn: Positive,
    /// Tangential stiffness (N/m; 2D: Pa).
    pub kt: NonNegative,
    /// Normal bond strength Rn (N; 2D: N per m of thickness, N/m).
    pub rn: Positive,
    /// Tangential bond strength Rt (N; 2D: N/m).
    pub rt: Positive,
    /// Friction coefficient of contacts between particles.
    pub friction: NonNegative,
    /// Thermal properties, needed when the scene has a `heat` section.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub thermal: Option<crate::scene::heat_section::RockThermalSpec>,
    /// Bonds that also carry bending and twisting moments (the parallel-bond style of
    /// `rockcut_systems::bond_moments`); absent: the paper's bond law, forces only.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub moments: Option<MomentSpec>,
    /// Coefficient of restitution e of unbonded contacts between particles (0 < e ≤ 1):
    /// normal and tangential dashpots of damping ratio ζ = −ln e / √(π² + ln² e); absent:
    /// elastic contacts.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub restitution: Option<Restitution>,
    /// Damping ratio ζ of the intact bonds' dashpots (fraction of critical, [0, 1)); absent: 0.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub bond_damping_ratio: Option<Fraction>,
    /// Bonds that soften after their peak and spend a fracture energy (the softening style of
    /// `rockcut_systems::softening`); absent: the paper's elastic-brittle bonds.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub fracture: Option<crate::scene::fracture_section::FractureSpec>,
}

/// A coefficient of restitution, in (0, 1].
#[derive(Clone, Copy, Debug, PartialEq, Deserialize)]
#[serde(try_from = "f64")]
pub struct Restitution(pub f64);

impl TryFrom<f64> for Restitution {
    type Error = String;
    fn try_from(v: f64) -> Result<Self, String> {
        if v > 0.0 && v <= 1.0 {
            Ok(Self(v))
        } else {
            Err(format!(
                "{v}: a coefficient of restitution lies in (0, 1] (rebound over approach speed; 1 is elastic, rock on rock 0.2–0.6)"
            ))
        }
    }
}

impl Restitution {
    /// The damping ratio of the contact's dashpots; 0 without a restitution.
    pub fn damping_ratio(e: Option<Restitution>) -> f64 {
        e.map_or(0.0, |e| {
            rockcut_systems::params::damping_ratio_of_restitution(e.0)
        })
    }
}

/// The moment-carrying bond's parameters.
#[derive(Clone, Copy, Debug, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct MomentSpec {
    /// λ: the bond's radius as a fraction of the smaller particle's radius.
    pub radius_ratio: BondRadiusRatio,
    /// β: how much of the moment's stress counts against the bond's strength (1: the parallel
    /// bond of Potyondy & Cundall, 0: moments stiffen but do not weaken).
    #[serde(default = "full_contribution")]
    pub moment_contribution: UnitFraction,
}

fn full_contribution() -> UnitFraction {
    UnitFraction(1.0)
}

/// λ in (0, 1]: a bond no wider than its smaller particle.
#[derive(Clone, Copy, Debug, PartialEq, Deserialize)]
#[serde(try_from = "f64")]
pub struct BondRadiusRatio(pub f64);

impl TryFrom<f64> for BondRadiusRatio {
    type Error = String;
    fn try_from(v: f64) -> Result<Self, String> {
        if v > 0.0 && v <= 1.0 {
            Ok(Self(v))
        } else {
            Err(format!(
                "{v}: the bond's radius as a fraction of the smaller particle's must lie in (0, 1] (1.0 is the usual choice); remove `moments` for the paper's bond law without moments"
            ))
        }
    }
}

impl MaterialSpec {
    pub fn to_material(self) -> Material {
        Material {
            density: self.density.0,
            kn: self.kn.0,
            kt: self.kt.0,
            rn: self.rn.0,
            rt: self.rt.0,
            friction: self.friction.0,
            contact_damping_ratio: Restitution::damping_ratio(self.restitution),
            bond_damping_ratio: self.bond_damping_ratio.map_or(0.0, |z| z.0),
        }
    }
}

#[derive(Clone, Copy, Debug, PartialEq, Deserialize, Serialize)]
pub enum DampingSpec {
    None,
    Local { coefficient: Fraction },
    Viscous { ratio: Fraction },
}

impl std::fmt::Display for DampingSpec {
    /// As a scene file writes it: `Local(coefficient: 0.7)`.
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            DampingSpec::None => write!(f, "None"),
            DampingSpec::Local { coefficient } => {
                write!(f, "Local(coefficient: {})", coefficient.0)
            }
            DampingSpec::Viscous { ratio } => write!(f, "Viscous(ratio: {})", ratio.0),
        }
    }
}

pub fn default_damping() -> DampingSpec {
    DampingSpec::Local {
        coefficient: Fraction(0.7),
    }
}

impl DampingSpec {
    pub fn to_damping(self) -> Damping {
        match self {
            DampingSpec::None => Damping::None,
            DampingSpec::Local { coefficient } => Damping::Local {
                coefficient: coefficient.0,
            },
            DampingSpec::Viscous { ratio } => Damping::Viscous { ratio: ratio.0 },
        }
    }
}

#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SpecimenSpec {
    /// Name of an entry of `materials`.
    pub material: String,
    pub shape: ShapeSpec,
    pub packing: packing_file::SpecimenPacking,
    /// Bond gap tolerance: pairs whose surface gap is at most this fraction of their mean
    /// radius are bonded. Unset: the material file's (its micro parameters hold for it), else
    /// [`default_bond_gap`].
    #[serde(default)]
    pub bond_gap: Option<NonNegative>,
}

impl SpecimenSpec {
    /// The bond gap tolerance this specimen is bonded with.
    pub fn bond_gap(&self) -> f64 {
        self.bond_gap.unwrap_or_else(default_bond_gap).0
    }
}

pub fn default_bond_gap() -> NonNegative {
    NonNegative(0.05)
}

#[derive(Clone, Copy, Debug, Deserialize)]
#[serde(try_from = "RawShape")]
pub struct ShapeSpec(pub Region);

#[derive(Clone, Copy, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
enum RawShape {
    Box {
        min: DVec3,
        max: DVec3,
    },
    Cylinder {
        center: DVec3,
        axis: Axis,
        radius: Positive,
        length: Positive,
    },
    Disc {
        center: DVec3,
        radius: Positive,
    },
}

impl TryFrom<RawShape> for ShapeSpec {
    type Error = String;
    fn try_from(raw: RawShape) -> Result<Self, String> {
        Ok(ShapeSpec(match raw {
            RawShape::Box { min, max } => {
                if max.x <= min.x || max.y <= min.y || max.z < min.z {
                    return Err(format!(
                        "Box max {max} must exceed min {min} in x and y (and not be below it in z); \
                         swap or correct the corners"
                    ));
                }
                Region::Box { min, max }
            }
            RawShape::Cylinder {
                center,
                axis,
                radius,
                length,
            } => Region::Cylinder {
                center,
                axis,
                radius: radius.0,
                length: length.0,
            },
            RawShape::Disc { center, radius } => Region::Disc {
                center,
                radius: radius.0,
            },
        }))
    }
}

#[derive(Clone, Copy, Debug, Deserialize)]
#[serde(try_from = "RawPacking")]
pub struct PackingSpec(pub PackingKind);

/// A packing as a file gives it, read and written.
#[derive(Clone, Copy, Debug, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
enum RawPacking {
    Random {
        r_min: Positive,
        r_max: Positive,
        #[serde(default)]
        seed: u64,
        #[serde(default, skip_serializing_if = "Option::is_none")]
        solid_fraction: Option<Fraction>,
    },
    Regular {
        radius: Positive,
    },
}

/// Written as a file gives it ([`RawPacking`]): `solid_fraction` only when it is set.
impl Serialize for PackingSpec {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        match self.0 {
            PackingKind::Random {
                r_min,
                r_max,
                seed,
                solid_fraction,
            } => RawPacking::Random {
                r_min: Positive(r_min),
                r_max: Positive(r_max),
                seed,
                solid_fraction: solid_fraction.map(Fraction),
            },
            PackingKind::Regular { radius } => RawPacking::Regular {
                radius: Positive(radius),
            },
        }
        .serialize(s)
    }
}

impl TryFrom<RawPacking> for PackingSpec {
    type Error = String;
    fn try_from(raw: RawPacking) -> Result<Self, String> {
        Ok(PackingSpec(match raw {
            RawPacking::Random {
                r_min,
                r_max,
                seed,
                solid_fraction,
            } => Self::random(r_min, r_max, seed, solid_fraction)?,
            RawPacking::Regular { radius } => PackingKind::Regular { radius: radius.0 },
        }))
    }
}

impl PackingSpec {
    /// A random packing of radii in [r_min, r_max], checked.
    pub fn random(
        r_min: Positive,
        r_max: Positive,
        seed: u64,
        solid_fraction: Option<Fraction>,
    ) -> Result<PackingKind, String> {
        {
            {
                if r_min.0 > r_max.0 {
                    return Err(format!(
                        "r_min = {} m is larger than r_max = {} m; swap them",
                        r_min.0, r_max.0
                    ));
                }
                // The time step and the neighbour search follow the smallest particle.
                if r_max.0 > 10.0 * r_min.0 {
                    return Err(format!(
                        "r_max / r_min = {:.3e} is over 10: the time step and the neighbour \
                         search would follow the smallest particle; rocks are packed with \
                         ratios of 1.5 to 3",
                        r_max.0 / r_min.0
                    ));
                }
                Ok(PackingKind::Random {
                    r_min: r_min.0,
                    r_max: r_max.0,
                    seed,
                    solid_fraction: solid_fraction.map(|f| f.0),
                })
            }
        }
    }
}

#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct WallSpec {
    pub name: String,
    /// A point on the wall at t = 0 (m).
    pub point: DVec3,
    /// Normal pointing towards the particles (any length but zero).
    pub normal: DVec3,
    #[serde(default)]
    pub velocity: DVec3,
    pub kn: Positive,
    pub kt: NonNegative,
    #[serde(default)]
    pub friction: NonNegative,
    /// Coefficient of restitution of the wall's contacts (absent: elastic).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub restitution: Option<Restitution>,
}

/// A rigid cutting tool.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ToolSpec {
    /// Letters, digits, '_' and '-': it names the output files.
    pub name: String,
    pub shape: ToolShapeSpec,
    /// World position of the body origin at t = 0 (m): a pick's apex, a disc's centre, a mesh's
    /// origin.
    pub position: DVec3,
    /// Initial rotation of the body frame (none: x cutting direction, y away from the rock).
    #[serde(default)]
    pub rotation: Option<RotationSpec>,
    pub motion: MotionSpec,
    pub kn: Positive,
    pub kt: NonNegative,
    #[serde(default)]
    pub friction: NonNegative,
    /// Coefficient of restitution of the tool's contacts with the rock (absent: elastic).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub restitution: Option<Restitution>,
    /// 2D: the tool made of discrete elements filling its section (absent: its surface); see
    /// `element_tools`.
    #[serde(default)]
    pub elements: Option<crate::scene::element_tools::ElementsSpec>,
}

#[derive(Clone, Copy, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RotationSpec {
    pub axis: DVec3,
    pub angle_deg: f64,
}

#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub enum ToolShapeSpec {
    /// Point-attack pick (m, degrees); its apex is the body origin.
    Pick {
        tip_radius: Positive,
        cone_angle_deg: Positive,
        tip_length: Positive,
        body_diameter: Positive,
        body_length: Positive,
        attack_deg: f64,
        #[serde(default)]
        tilt_deg: f64,
        #[serde(default)]
        segments: Option<u32>,
    },
    /// Disc cutter (m, degrees); its centre is the body origin and its axle the body z axis.
    Disc {
        diameter: Positive,
        tip_width: NonNegative,
        edge_angle_deg: Positive,
        ring_depth: Positive,
        #[serde(default)]
        segments: Option<u32>,
    },
    /// A closed triangle mesh from an STL (binary or ASCII) or OBJ file, in metres times `scale`.
    Mesh {
        file: String,
        #[serde(default)]
        scale: Option<Positive>,
    },
    /// A 2D tool section: a closed polyline in the x–y plane (m).
    Polyline { points: Vec<DVec3> },
}

#[derive(Clone, Copy, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub enum MotionSpec {
    /// Constant velocity (m/s).
    Translate { velocity: DVec3 },
    /// Rotation at `omega` (rad/s, right-handed about `axis`) about an axis through `center`,
    /// which moves at `swing` (m/s): a cutterhead that turns and swings.
    Rotate {
        center: DVec3,
        axis: DVec3,
        omega: f64,
        #[serde(default)]
        swing: DVec3,
    },
    /// A disc rolling without slip: its centre moves at `velocity` and it turns at |v|/R about
    /// its axle; `toward_rock` points from the centre to the contact; `radius` defaults to the
    /// disc's. With `free_inertia` (kg·m² about the axle; 2D per m of thickness) the disc rolls
    /// freely instead: it starts at |v|/R and the contact torque about the axle drives its spin.
    Roll {
        velocity: DVec3,
        toward_rock: DVec3,
        #[serde(default)]
        radius: Option<Positive>,
        #[serde(default)]
        free_inertia: Option<Positive>,
    },
}

#[derive(Clone, Copy, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TimeSpec {
    pub dt: DtSpec,
    pub end: EndSpec,
}

#[derive(Clone, Copy, Debug, Deserialize)]
pub enum DtSpec {
    /// Δt = safety × critical time step.
    Auto { safety: SafetyFactor },
    /// A fixed Δt (s); it must not exceed the critical time step.
    Fixed(Positive),
}

/// A safety factor in (0, 1].
#[derive(Clone, Copy, Debug, PartialEq, Deserialize)]
#[serde(try_from = "f64")]
pub struct SafetyFactor(pub f64);

impl TryFrom<f64> for SafetyFactor {
    type Error = String;
    fn try_from(v: f64) -> Result<Self, String> {
        if v > 0.0 && v <= 1.0 {
            Ok(Self(v))
        } else {
            Err(format!(
                "safety factor {v} must lie in (0, 1]; 0.5 is a sound choice"
            ))
        }
    }
}

#[derive(Clone, Copy, Debug, Deserialize)]
pub enum EndSpec {
    Steps(u64),
    Seconds(Positive),
    /// When the first tool's reference point has travelled this far (m) at its start speed.
    Travel(Positive),
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, Deserialize)]
pub enum ColorBy {
    Speed,
    Damage,
    /// The block in one colour, every detached fragment in another.
    Fragment,
    /// Temperature, from the heat section's `initial_c` (blue) to the hottest seen so far
    /// (red); needs a `heat` section.
    Temperature,
}

#[derive(Clone, Copy, Debug, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct OutputSpec {
    /// Steps between rows of the wall force CSV files.
    pub force_interval: u64,
    /// Steps between Rerun frames.
    pub rerun_interval: u64,
    /// Field that colours the particles in Rerun.
    pub color_by: ColorBy,
    /// Verlet skin as a fraction of the smallest particle radius.
    pub skin_ratio: f64,
    /// The lengths of the rule that finds each tool's steady cut.
    pub steady: SteadySpec,
}

/// The lengths of the steady-cut rule (m of tool travel, docs/validation.md); each left out is a
/// multiple of the rock's mean particle diameter d: window 4d, settle 4d, wavelength 2d.
#[derive(Clone, Copy, Debug, Default, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SteadySpec {
    /// The travel the tool's contact count is averaged over to tell engagement.
    pub window_m: Option<Positive>,
    /// The travel after full engagement that still counts as start-up.
    pub settle_m: Option<Positive>,
    /// The low-pass cut-off as a wavelength of travel (cut-off frequency = speed / wavelength).
    pub lowpass_wavelength_m: Option<Positive>,
}

impl Default for OutputSpec {
    fn default() -> Self {
        Self {
            force_interval: 10,
            rerun_interval: 500,
            color_by: ColorBy::Damage,
            skin_ratio: 0.2,
            steady: SteadySpec::default(),
        }
    }
}

/// A scene error: the file, the line and column, what is wrong and how to fix it.
#[derive(Clone, Debug, PartialEq)]
pub struct SceneError {
    pub file: PathBuf,
    pub line: usize,
    pub column: usize,
    pub message: String,
}

impl fmt::Display for SceneError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if self.line == 0 {
            write!(f, "{}: {}", self.file.display(), self.message)
        } else {
            write!(
                f,
                "{}:{}:{}: {}",
                self.file.display(),
                self.line,
                self.column,
                self.message
            )
        }
    }
}

impl std::error::Error for SceneError {}

/// A parsed scene with its source text, so that later checks can point into the file.
#[derive(Clone, Debug)]
pub struct SceneFile {
    pub path: PathBuf,
    pub text: String,
    pub scene: Scene,
    /// What is allowed but probably not meant (shown by `check` and `run`).
    pub warnings: Vec<String>,
}

impl SceneFile {
    /// An error at the `occurrence`-th (0-based) appearance of field `key` in the file.
    pub fn error_at(&self, key: &str, occurrence: usize, message: String) -> SceneError {
        error_at(&self.path, &self.text, key, occurrence, message)
    }

    /// An error at the first field `key`, or at `fallback` (its section) where the scene leaves
    /// the field out.
    pub fn error_at_or(&self, key: &str, fallback: &str, message: String) -> SceneError {
        let key = match locate_field(&self.text, key, 0) {
            Some(_) => key,
            None => fallback,
        };
        self.error_at(key, 0, message)
    }

    /// Reads the particles of every specimen packed from a file (relative to the scene's folder).
    fn read_packing_files(&mut self) -> Result<(), SceneError> {
        let dir = self.path.parent().unwrap_or(Path::new(".")).to_owned();
        let dim = self.scene.dimension;
        let limit = crate::scene::checks::max_particles();
        for k in 0..self.scene.specimens.len() {
            let region = self.scene.specimens[k].shape.0;
            if let packing_file::SpecimenPacking::File { path, particles } =
                &mut self.scene.specimens[k].packing
            {
                let read = packing_file::read_particles(&dir.join(&*path), dim, &region, limit);
                match read {
                    Ok(p) => *particles = p,
                    Err(message) => {
                        return Err(error_at(&self.path, &self.text, "File", 0, message))
                    }
                }
            }
        }
        Ok(())
    }

    /// Reads every `material_files` entry into `materials`, checking that it fits the scene.
    fn include_material_files(&mut self) -> Result<(), SceneError> {
        let dir = self.path.parent().unwrap_or(Path::new("."));
        let entries: Vec<(String, String)> = self
            .scene
            .material_files
            .iter()
            .map(|(k, v)| (k.clone(), v.clone()))
            .collect();
        for (name, relative) in entries {
            let at = |message: String| self.error_at(&format!("\"{name}\""), 0, message);
            if self.scene.materials.contains_key(&name) {
                return Err(at(format!(
                    "material \"{name}\" is defined both in materials and in material_files; rename one"
                )));
            }
            let path = dir.join(&relative);
            let material = crate::scene::material_file::MaterialFile::load(&path)
                .map_err(|e| at(format!("material \"{name}\" from {relative}: {e}")))?;
            if material.material.dimension != self.scene.dimension {
                return Err(at(format!(
                    "{} is a {:?} material but the scene is {:?}; use a material calibrated for {:?}",
                    path.display(),
                    material.material.dimension,
                    self.scene.dimension,
                    self.scene.dimension
                )));
            }
            if material.material.damping != self.scene.damping {
                self.warnings.push(format!(
                    "the scene's damping {} is not the {} that material \"{name}\" ({relative}) was calibrated under: its strengths hold under that damping, and cutting forces can differ many times (docs/validation.md)",
                    self.scene.damping, material.material.damping
                ));
            }
            let (r_min, r_max) = material.radius_range();
            let gap = material.material.bond_gap;
            for (k, sp) in self.scene.specimens.iter_mut().enumerate() {
                if sp.material != name {
                    continue;
                }
                let (a, b) = sp.packing.radius_range();
                if (a / r_min - 1.0).abs() > 0.1 || (b / r_max - 1.0).abs() > 0.1 {
                    self.warnings.push(format!(
                        "specimen {k} packs radii {a:e}–{b:e} m, but material \"{name}\" ({relative}) holds for {r_min:e}–{r_max:e} m; scale its parameters (scenes/materials/README.md) or recalibrate with `rockcut calibrate --radii {a:e}..{b:e}`"
                    ));
                }
                match sp.bond_gap {
                    None => sp.bond_gap = Some(gap),
                    Some(g) if (g.0 - gap.0).abs() > 1e-12 => self.warnings.push(format!(
                        "specimen {k} is bonded with bond_gap {}, but material \"{name}\" ({relative}) was calibrated with bond_gap {}: its macro properties hold for that bond network only; leave bond_gap out to use the material's",
                        g.0, gap.0
                    )),
                    Some(_) => {}
                }
            }
            let mut micro = material.material.micro;
            micro.thermal = micro.thermal.or(material.material.thermal);
            self.scene.materials.insert(name, micro);
        }
        Ok(())
    }

    /// The checks that need the whole scene: what refers to what, and what fits which dimension.
    fn check_references(&self) -> Result<(), SceneError> {
        self.check_specimens()?;
        self.check_names()?;
        self.check_tool_shapes()?;
        self.check_walls()?;
        self.check_output()
    }

    /// A material and a specimen at least, each specimen of a defined material and of a shape of
    /// the scene's dimension.
    fn check_specimens(&self) -> Result<(), SceneError> {
        let s = &self.scene;
        if s.materials.is_empty() {
            return Err(self.error_at(
                "materials",
                0,
                "no material is defined; add one, e.g. materials: { \"rock\": (density: 2650, kn: 1.6e10, kt: 3.2e9, rn: 2.9e4, rt: 2.9e4, friction: 0.5) }".into(),
            ));
        }
        if s.specimens.is_empty() {
            return Err(self.error_at(
                "specimens",
                0,
                "the scene has no specimen; add one under specimens: [ ... ]".into(),
            ));
        }
        for (k, sp) in s.specimens.iter().enumerate() {
            if !s.materials.contains_key(&sp.material) {
                let known: Vec<_> = s.materials.keys().map(|k| format!("\"{k}\"")).collect();
                return Err(self.error_at(
                    "material",
                    k,
                    format!(
                        "specimen {k} uses material \"{}\", which is not defined; use one of {}",
                        sp.material,
                        known.join(", ")
                    ),
                ));
            }
            if s.dimension == Dimension::D2 && matches!(sp.shape.0, Region::Cylinder { .. }) {
                return Err(self.error_at(
                    "Cylinder",
                    0,
                    "a Cylinder is a 3D shape; in a D2 scene use Disc(center: (x, y, 0), radius: r) or Box".into(),
                ));
            }
            if s.dimension == Dimension::D3 && matches!(sp.shape.0, Region::Disc { .. }) {
                return Err(self.error_at(
                    "Disc",
                    0,
                    "a Disc is a 2D shape; in a D3 scene use Cylinder(center, axis, radius, length) or Box".into(),
                ));
            }
            if let (Dimension::D3, Region::Box { min, max }) = (s.dimension, sp.shape.0) {
                if max.z <= min.z {
                    return Err(self.error_at(
                        "shape",
                        k,
                        format!("a D3 Box needs max.z > min.z (got {} and {})", max.z, min.z),
                    ));
                }
            }
        }
        Ok(())
    }

    /// Walls and tools name output files: each name safe in a file name and its own.
    fn check_names(&self) -> Result<(), SceneError> {
        let s = &self.scene;
        let file_safe = |n: &str| {
            !n.is_empty()
                && n.chars()
                    .all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-')
        };
        let mut names = std::collections::HashSet::new();
        for (k, name) in s
            .walls
            .iter()
            .map(|w| &w.name)
            .chain(s.tools.iter().map(|t| &t.name))
            .enumerate()
        {
            if !file_safe(name) {
                return Err(self.error_at(
                    "name",
                    k + 1,
                    format!("the name \"{name}\" names an output file; use letters, digits, '_' and '-' only"),
                ));
            }
            if !names.insert(name.clone()) {
                return Err(self.error_at(
                    "name",
                    k + 1,
                    format!("two walls or tools are called \"{name}\"; give each its own name"),
                ));
            }
        }
        Ok(())
    }

    /// A mesh tool in 3D only, a polyline section in 2D only.
    fn check_tool_shapes(&self) -> Result<(), SceneError> {
        let s = &self.scene;
        for (k, t) in s.tools.iter().enumerate() {
            let fix = match (&t.shape, s.dimension) {
                (ToolShapeSpec::Mesh { .. }, Dimension::D2) => {
                    Some("a Mesh tool needs a D3 scene; in 2D give the tool's section as Polyline(points: [...])")
                }
                (ToolShapeSpec::Polyline { .. }, Dimension::D3) => {
                    Some("a Polyline tool is a 2D section; in a D3 scene use Pick, Disc or Mesh")
                }
                _ => None,
            };
            if let Some(fix) = fix {
                return Err(self.error_at("shape", s.specimens.len() + k, fix.into()));
            }
        }
        Ok(())
    }

    /// Every wall faces somewhere: a nonzero normal.
    fn check_walls(&self) -> Result<(), SceneError> {
        for (k, w) in self.scene.walls.iter().enumerate() {
            if w.normal.length() == 0.0 {
                return Err(self.error_at(
                    "normal",
                    k,
                    format!("wall \"{}\" has a zero normal; give the direction towards the particles, e.g. (0, 1, 0)", w.name),
                ));
            }
        }
        Ok(())
    }

    /// Output intervals of a step at least and a positive skin (a physics' colouring is its
    /// own check).
    fn check_output(&self) -> Result<(), SceneError> {
        let o = &self.scene.output;
        if o.force_interval == 0 || o.rerun_interval == 0 {
            return Err(self.error_at(
                "output",
                0,
                "force_interval and rerun_interval must be at least 1 step".into(),
            ));
        }
        if !(o.skin_ratio > 0.0 && o.skin_ratio.is_finite()) {
            return Err(self.error_at(
                "skin_ratio",
                0,
                format!(
                    "skin_ratio = {} must be > 0 (0.2 is a sound choice)",
                    o.skin_ratio
                ),
            ));
        }
        Ok(())
    }
}

/// The text of the `what` (e.g. "scene file") at `path`, or an error that names it.
pub fn read_text(path: &Path, what: &str) -> Result<String, SceneError> {
    std::fs::read_to_string(path).map_err(|e| SceneError {
        file: path.to_owned(),
        line: 0,
        column: 0,
        message: format!("cannot read the {what}: {e}"),
    })
}

/// The options scene and material files are read and written with: `Some` left implicit, as
/// people write it.
pub fn ron_options() -> ron::Options {
    ron::Options::default().with_default_extension(ron::extensions::Extensions::IMPLICIT_SOME)
}

/// Parses RON text (optional fields take plain values: `segments: 16`, not `Some(16)`) into an
/// error that names the file, line and column.
pub fn parse_ron<T: serde::de::DeserializeOwned>(path: &Path, text: &str) -> Result<T, SceneError> {
    parse_ron_under(path, text, "")
}

/// [`parse_ron`] of the value of section `section` (the scene's text with the rest blanked):
/// the fields its errors name start with the section's key.
pub fn parse_ron_under<T: serde::de::DeserializeOwned>(
    path: &Path,
    text: &str,
    section: &str,
) -> Result<T, SceneError> {
    let options = ron_options();
    let under = |path: &str| match (section, path) {
        ("", p) => p.to_owned(),
        (s, "") => s.to_owned(),
        (s, p) => format!("{s}.{p}"),
    };
    let spanned = |e: ron::error::SpannedError, field: String| {
        let (line, column) = where_to_fix(text, &e);
        SceneError {
            file: path.to_owned(),
            line,
            column,
            message: format!("{field}{}", with_hint(&e.code)),
        }
    };
    let mut de = ron::Deserializer::from_str_with_options(text, &options)
        .map_err(|e| spanned(e, String::new()))?;
    let value = serde_path_to_error::deserialize(&mut de).map_err(|e| {
        // A syntax error has no field yet: its path ends in `?`, and the place is given as the
        // value it is in.
        let path = e.path().to_string();
        let path = if path == "." { String::new() } else { path };
        let field = match path.strip_suffix(".?").or(path.strip_suffix('?')) {
            _ if path.is_empty() && section.is_empty() => String::new(),
            Some("") if section.is_empty() => String::new(),
            Some(within) => format!("in {}: ", under(within)),
            None => format!("{}: ", under(&path)),
        };
        let inner = e.into_inner();
        spanned(de.span_error(inner), field)
    })?;
    de.end()
        .map_err(|e| spanned(de.span_error(e), String::new()))?;
    Ok(value)
}

/// Where to point for a syntax error: ron notices a missing comma only at the next value,
/// often on the next line, so that one is placed just after the value before it.
fn where_to_fix(text: &str, e: &ron::error::SpannedError) -> (usize, usize) {
    let (line, col) = (e.span.start.line, e.span.start.col);
    if !matches!(e.code, ron::Error::ExpectedComma) {
        return (line, col);
    }
    let lines: Vec<&str> = text.lines().collect();
    let before_error = |l: usize| -> &str {
        let full = lines.get(l - 1).copied().unwrap_or("");
        let code = full.split("//").next().unwrap_or("");
        if l == line {
            let end = code
                .char_indices()
                .nth(col.saturating_sub(1))
                .map_or(code.len(), |(i, _)| i);
            &code[..end]
        } else {
            code
        }
    };
    (1..=line)
        .rev()
        .find_map(|l| {
            let code = before_error(l).trim_end();
            (!code.is_empty()).then(|| (l, code.chars().count() + 1))
        })
        .unwrap_or((line, col))
}

/// An error at the `occurrence`-th (0-based) appearance of field `key` in `text`.
pub fn error_at(
    path: &Path,
    text: &str,
    key: &str,
    occurrence: usize,
    message: String,
) -> SceneError {
    let (line, column) = locate_field(text, key, occurrence).unwrap_or((0, 0));
    SceneError {
        file: path.to_owned(),
        line,
        column,
        message,
    }
}

/// Adds a fix to ron's messages where one is obvious.
fn with_hint(code: &ron::Error) -> String {
    let message = code.to_string();
    let syntax = match code {
        ron::Error::ExpectedComma => Some(
            "a comma is missing after this value: fields and list items are separated by commas",
        ),
        ron::Error::ExpectedIdentifier => Some(
            "a field name was expected here: a parenthesis or bracket may be missing or extra \
             just before it",
        ),
        ron::Error::ExpectedStructLikeEnd | ron::Error::ExpectedArrayEnd => {
            Some("a closing parenthesis or bracket is missing, or a comma between two values")
        }
        ron::Error::Eof => {
            Some("the file ends inside a value: a closing parenthesis or bracket is missing")
        }
        ron::Error::TrailingCharacters => {
            Some("text follows the end of the scene: a closing parenthesis closes it too early")
        }
        _ => None,
    };
    if let Some(fix) = syntax {
        return format!("{message}: {fix}");
    }
    let message = message.as_str();
    if message.contains("Unexpected missing field") || message.contains("missing field") {
        format!("{message}; add the field (scenes/README.md lists every field with its unit)")
    } else if message.contains("Unexpected field") || message.contains("unknown field") {
        format!(
            "{message}; remove it or correct its spelling, or close the value before it (a missing parenthesis puts the next field inside it; scenes/README.md lists the fields)"
        )
    } else {
        message.to_owned()
    }
}

/// Line and column (1-based) of the `occurrence`-th appearance of `key` as a whole word.
fn locate_field(text: &str, key: &str, occurrence: usize) -> Option<(usize, usize)> {
    let is_word = |c: char| c.is_alphanumeric() || c == '_';
    let mut seen = 0;
    for (line_no, line) in text.lines().enumerate() {
        let code = line.split("//").next().unwrap_or("");
        let mut from = 0;
        while let Some(pos) = code[from..].find(key) {
            let at = from + pos;
            let before = code[..at].chars().next_back();
            let after = code[at + key.len()..].chars().next();
            if !before.is_some_and(is_word) && !after.is_some_and(is_word) {
                if seen == occurrence {
                    return Some((line_no + 1, code[..at].chars().count() + 1));
                }
                seen += 1;
            }
            from = at + key.len();
        }
    }
    None
}

/// The first of `names` (a section's per-tool entries) that is not a tool of `scene`.
pub fn unknown_tool<'a>(
    scene: &Scene,
    mut names: impl Iterator<Item = &'a String>,
) -> Option<&'a String> {
    names.find(|name| !scene.tools.iter().any(|t| &t.name == *name))
}
