//! The `energy` section: the energy ledger of `rockcut_systems::energy` (where the tools' work
//! went), its `energy.csv` history and its summary entry. Absent: no ledger.

use std::sync::Arc;

use serde::{Deserialize, Serialize};

use rockcut_systems::energy::{EnergyLedger, EnergyPhysics, EnergyTerms};
use rockcut_systems::Simulation;

use crate::error::AppError;
use crate::physics::{parse_section, AppPhysics, SceneSection, SectionParser, SummaryEntry};
use crate::run::summary_figures::present;
use crate::scene::{Scene, SceneError, SceneFile};
use crate::view::plot::LinePlot;
use crate::view::report_kit::{
    decimate, figure, num, or_nan, series, table, Columns, ReportRun, BLUE, BROWN, GREEN, GREY,
    MAX_POINTS, ORANGE, PURPLE, RED,
};

/// The energy ledger's application side.
pub struct Energy;

impl AppPhysics for Energy {
    fn name(&self) -> &'static str {
        EnergySection::KEY
    }

    fn section(&self) -> Option<SectionParser> {
        Some(parse_section::<EnergySection>)
    }

    fn build(&self, file: &SceneFile, sim: &mut Simulation) -> Result<(), SceneError> {
        if let Some(energy) = energy_physics(&file.scene) {
            sim.add_physics(energy);
        }
        Ok(())
    }

    fn series_files(&self, sim: &Simulation) -> Vec<(String, Vec<u8>)> {
        energy_csv(sim).into_iter().collect()
    }

    fn summary(&self, sim: &Simulation) -> Option<Arc<dyn SummaryEntry>> {
        EnergySummary::of(sim).map(|s| Arc::new(s) as _)
    }

    fn report(&self, run: &ReportRun) -> Result<String, AppError> {
        run.energy()
    }
}

impl SceneSection for EnergySection {
    const KEY: &'static str = "energy";
}

/// The scene's `energy` section.
#[derive(Clone, Copy, Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct EnergySection {
    /// Steps between samples (default: the output's force_interval).
    #[serde(default)]
    pub interval: Option<u64>,
}

/// The ledger plugin of a scene; `None` without an `energy` section.
pub fn energy_physics(scene: &Scene) -> Option<EnergyPhysics> {
    scene.section::<EnergySection>().map(|e| EnergyPhysics {
        interval: e.interval.unwrap_or(scene.output.force_interval).max(1),
    })
}

/// The CSV columns, in the order of [`row`].
const COLUMNS: [&str; 21] = [
    "t",
    "tool_work",
    "wall_work",
    "support_work",
    "gravity_work",
    "kinetic_translation",
    "kinetic_rotation",
    "strain_bonds",
    "strain_contacts",
    "strain_tools",
    "strain_walls",
    "friction_rock_rock",
    "friction_rock_tool",
    "friction_rock_wall",
    "dashpots",
    "global_damping",
    "broken_bonds",
    "fracture",
    "input",
    "stored_change",
    "balance_error",
];

fn row(s: &EnergyTerms, first: &EnergyTerms) -> [f64; 21] {
    [
        s.time_s,
        s.tool_work,
        s.wall_work,
        s.support_work,
        s.gravity_work,
        s.kinetic_translation,
        s.kinetic_rotation,
        s.strain_bonds,
        s.strain_contacts,
        s.strain_tools,
        s.strain_walls,
        s.friction_rock_rock,
        s.friction_rock_tool,
        s.friction_rock_wall,
        s.dashpots,
        s.global_damping,
        s.broken_bonds,
        s.fracture,
        s.input(),
        s.stored() - first.stored(),
        s.balance_error(first),
    ]
}

/// `energy.csv`: one row per sample (J; 2D per m of thickness); `None` without a ledger.
pub fn energy_csv(sim: &Simulation) -> Option<(String, Vec<u8>)> {
    let ledger = sim.world.get_resource::<EnergyLedger>()?;
    let first = ledger.samples.first().copied().unwrap_or_default();
    let mut out = csv::Writer::from_writer(Vec::new());
    out.write_record(COLUMNS).expect("in memory");
    for s in &ledger.samples {
        out.write_record(row(s, &first).iter().map(|v| format!("{v:.9e}")))
            .expect("in memory");
    }
    Some(("energy.csv".into(), out.into_inner().expect("in memory")))
}

/// What the summary says of the ledger: each term at the last sample, the balance error and
/// the shares of the input that each channel took.
#[derive(Clone, Debug, Serialize)]
pub struct EnergySummary {
    pub samples: usize,
    /// The terms at the last sample (J); stored energies are those of that state.
    pub terms: EnergyTerms,
    pub input_j: f64,
    pub stored_change_j: f64,
    pub dissipated_j: f64,
    /// input − stored change − dissipated (J).
    pub balance_error_j: f64,
    /// |balance error| over the larger of the input and the dissipated energy.
    pub balance_error_relative: f64,
    /// Global (Local/Viscous) damping's share of the input.
    pub global_damping_share: f64,
}

impl EnergySummary {
    pub fn of(sim: &Simulation) -> Option<Self> {
        let ledger = sim.world.get_resource::<EnergyLedger>()?;
        let first = ledger.samples.first().copied().unwrap_or_default();
        let last = ledger.samples.last().copied().unwrap_or_default();
        let input = last.input();
        Some(Self {
            samples: ledger.samples.len(),
            terms: last,
            input_j: input,
            stored_change_j: last.stored() - first.stored(),
            dissipated_j: last.dissipated(),
            balance_error_j: last.balance_error(&first),
            balance_error_relative: ledger.relative_error(),
            global_damping_share: if input > 0.0 {
                last.global_damping / input
            } else {
                0.0
            },
        })
    }
}

/// One place the ledger's input went: its label, its column in energy.csv, its colour and the
/// summary's figure (J).
struct EnergyChannel {
    label: &'static str,
    column: &'static str,
    color: [u8; 3],
    joules: Option<f64>,
}

/// The ledger's channels, the dissipated ones first and the stored change last.
fn energy_channels(e: &EnergyFigures) -> [EnergyChannel; 8] {
    let t = &e.terms;
    let channel = |label, column, color, joules| EnergyChannel {
        label,
        column,
        color,
        joules,
    };
    [
        channel(
            "friction rock–rock",
            "friction_rock_rock",
            BLUE,
            t.friction_rock_rock,
        ),
        channel(
            "friction rock–tool",
            "friction_rock_tool",
            ORANGE,
            t.friction_rock_tool,
        ),
        channel(
            "friction rock–wall",
            "friction_rock_wall",
            GREEN,
            t.friction_rock_wall,
        ),
        channel("dashpots", "dashpots", PURPLE, t.dashpots),
        channel("global damping", "global_damping", RED, t.global_damping),
        channel("broken bonds", "broken_bonds", GREY, t.broken_bonds),
        channel("fracture (softening bonds)", "fracture", BROWN, t.fracture),
        channel(
            "stored (change)",
            "stored_change",
            [0, 0, 0],
            e.stored_change_j,
        ),
    ]
}

/// The input, each channel's share of it and the balance error.
fn energy_table(e: &EnergyFigures, channels: &[EnergyChannel]) -> String {
    let input = or_nan(e.input_j);
    let share = |j: f64| {
        if input > 0.0 {
            format!("{} ({:.1} %)", num(j, "J"), 100.0 * j / input)
        } else {
            num(j, "J")
        }
    };
    let mut rows: Vec<(String, String)> = vec![(
        "input (tools, walls, supports, gravity)".into(),
        num(input, "J"),
    )];
    for c in channels {
        rows.push((c.label.into(), share(or_nan(c.joules))));
    }
    rows.push((
        "balance error".into(),
        format!(
            "{} ({:.2e} of the work)",
            num(or_nan(e.balance_error_j), "J"),
            or_nan(e.balance_error_relative)
        ),
    ));
    table(&rows)
}

/// The channels' histories stacked one on the other, beside the input.
fn energy_plot(c: &Columns, channels: &[EnergyChannel]) -> String {
    let t = c.column("t").unwrap_or_default();
    let mut stack = vec![0.0; t.len()];
    let mut lines = Vec::new();
    for channel in channels {
        let Some(values) = c.column(channel.column) else {
            continue;
        };
        for (s, v) in stack.iter_mut().zip(values) {
            *s += v;
        }
        let points: Vec<(f64, f64)> = t.iter().zip(&stack).map(|(a, b)| (a * 1e3, *b)).collect();
        lines.push(series(
            &format!("+ {}", channel.label),
            decimate(&points, MAX_POINTS),
            channel.color,
        ));
    }
    lines.push(series(
        "input",
        c.points("t", "input", (1e3, 1.0)),
        [0, 0, 0],
    ));
    let plot = LinePlot {
        title: "where the work went".into(),
        x_label: "time (ms)".into(),
        y_label: "energy (J)".into(),
        series: lines,
    };
    figure(plot.svg(), "Each curve adds one channel to those below it; the last stacked curve (stored change) should lie on the input: the gap is the balance error.")
}

/// The report's energy section: the ledger's table and its stacked channels.
impl ReportRun {
    /// The energy ledger: where the input went, as curves stacked one on the other (each the
    /// sum of the channels below it, the top one the stored change plus everything
    /// dissipated), beside the input; a table of the shares. Empty without a ledger.
    pub(crate) fn energy(&self) -> Result<String, AppError> {
        let Some(e) = self.figures.entry::<EnergyFigures>("energy")? else {
            return Ok(String::new());
        };
        let Some(c) = Columns::read(&self.dir.join("energy.csv")) else {
            return Ok(String::new());
        };
        let channels = energy_channels(&e);
        Ok(format!(
            "<h2>Energy</h2>\n{}{}",
            energy_table(&e, &channels),
            energy_plot(&c, &channels)
        ))
    }
}

/// The energy ledger ([`crate::scene::energy_section::EnergySummary`]).
#[derive(Clone, Debug, Deserialize)]
pub struct EnergyFigures {
    pub terms: EnergyTermFigures,
    #[serde(deserialize_with = "present")]
    pub input_j: Option<f64>,
    #[serde(deserialize_with = "present")]
    pub stored_change_j: Option<f64>,
    #[serde(deserialize_with = "present")]
    pub balance_error_j: Option<f64>,
    #[serde(deserialize_with = "present")]
    pub balance_error_relative: Option<f64>,
}

/// The dissipation channels of the ledger at its last sample (`rockcut_systems::energy::EnergyTerms`, J).
#[derive(Clone, Debug, Deserialize)]
pub struct EnergyTermFigures {
    #[serde(deserialize_with = "present")]
    pub friction_rock_rock: Option<f64>,
    #[serde(deserialize_with = "present")]
    pub friction_rock_tool: Option<f64>,
    #[serde(deserialize_with = "present")]
    pub friction_rock_wall: Option<f64>,
    #[serde(deserialize_with = "present")]
    pub dashpots: Option<f64>,
    #[serde(deserialize_with = "present")]
    pub global_damping: Option<f64>,
    #[serde(deserialize_with = "present")]
    pub broken_bonds: Option<f64>,
    #[serde(deserialize_with = "present")]
    pub fracture: Option<f64>,
}
