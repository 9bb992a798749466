//! The thermal model (paper section 4, eqs 3–4, Fig. 6b) as a physics plugin: frictional heat at
//! sliding rock–rock, rock–wall and rock–tool contacts, conduction between bonded and touching
//! particles, a conducting thermal body for each tool, conductance across the tool–rock
//! contact, convection from the free surfaces, all staggered after the mechanical step.
//!
//! Every mechanical step (stage Heat) the tool and wall contacts of that step exchange heat:
//! their friction work χ·|F_T·v_T|·Δt is split between tool and rock by the partition rule, and
//! conduction across each tool contact is integrated exactly for the pair. Every N steps a
//! thermal step of N·Δt collects the friction work the rock–rock contacts accumulated (not
//! sampled), conducts inside the rock and inside each tool, and convects to the ambient air.
//! Every exchange is a pairwise ±Q, so energy is conserved to rounding: [`HeatLedger`] checks it.

pub mod conduction;
pub mod exposure;
pub mod horizon;
pub mod tool_body;

use bevy_ecs::prelude::*;

use crate::bonds::Bonds;
use crate::contacts::Contacts;
use crate::interaction::Incidence;
use crate::neighbours::NeighbourList;
use crate::parallel::PAIRS_PER_TASK;
use crate::params::{Dimension, SimClock};
use crate::particles::Particles;
use crate::plugin::Physics;
use crate::stages::{mechanics_running, FrozenMechanics};
use crate::tools::{Tool, ToolContacts, ToolOrder};
use crate::walls::WallContacts;
use crate::{Simulation, Stage};

use conduction::{overlap_radius, pair_exchange, particle_conductance, tool_conductance};
pub use tool_body::{ContactHeat, TipMaterial, ToolThermal};

/// The longest thermal interval, in mechanical steps, so that temperatures stay current.
pub const MAX_INTERVAL: u64 = 1000;

/// Thermal steps between two updates of the rock's exposed surface (only after the neighbour
/// list has been rebuilt): convection acts over C/(hA), tens of seconds for millimetre
/// particles in air, so the free surface need not be found again every thermal step.
pub const EXPOSURE_INTERVAL: u64 = 100;

/// The default longest conduction sub-step, as a fraction of the shortest relaxation time
/// C/(ΣH + hA): stable (explicit Euler needs < 1) and within about 1 % of the exact decay of
/// the fastest mode. A steady-state problem may take up to 0.5.
pub const SUBSTEP_FRACTION: f64 = 0.02;

/// Thermal properties of a solid (SI).
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct ThermalSolid {
    /// kg/m³
    pub density: f64,
    /// W/(m·K)
    pub conductivity: f64,
    /// J/(kg·K)
    pub specific_heat: f64,
}

impl ThermalSolid {
    /// ρc (J/(m³·K)).
    pub fn volumetric_heat(&self) -> f64 {
        self.density * self.specific_heat
    }

    /// Thermal effusivity √(kρc) (W·s^½/(m²·K)): how strongly a body draws heat from a
    /// sliding contact (Blok; Charron).
    pub fn effusivity(&self) -> f64 {
        (self.conductivity * self.volumetric_heat()).sqrt()
    }
}

/// How the friction heat of a tool contact is split between tool and rock.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub enum Partition {
    /// The tool takes e_tool/(e_tool + e_rock) with e = √(kρc) (Blok's partition for two bodies
    /// in sliding contact, in Charron's form): WC–Co against sandstone gives the tool ≈ 0.87.
    Effusivity,
    /// The tool takes this fraction (0–1).
    ToolFraction(f64),
}

/// When the thermal step runs.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub enum ThermalInterval {
    /// N from stability (N·Δt ≤ `safety`·min C/ΣH) and accuracy (N·Δt ≤ `accuracy`·r_min/v,
    /// a fraction of the time a particle takes to pass a tool contact), at most
    /// [`MAX_INTERVAL`].
    Auto { safety: f64, accuracy: f64 },
    /// Every N mechanical steps.
    Every(u64),
}

/// The thermal model's parameters (SI, temperatures in °C).
#[derive(Resource, Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct HeatParameters {
    pub initial_c: f64,
    pub ambient_c: f64,
    /// χ of eq (4): the part of the friction work converted to heat.
    pub chi: f64,
    pub partition: Partition,
    /// Convection coefficients h of the rock's and the tools' free surfaces (W/(m²·K)).
    pub rock_convection: f64,
    pub tool_convection: f64,
    pub interval: ThermalInterval,
    /// The longest conduction sub-step over the shortest relaxation time (0–1, see
    /// [`SUBSTEP_FRACTION`]).
    pub substep_fraction: f64,
}

/// The rock materials' conductivity (W/(m·K), the solid's times the material's calibrated
/// conductivity factor) and effusivity, by material id.
#[derive(Resource, Clone, Debug, serde::Serialize, serde::Deserialize)]
pub struct RockThermal {
    pub conductivity: Vec<f64>,
    pub effusivity: Vec<f64>,
}

/// Thermal state of the rock particles, by particle slot. A component on the assembly entity.
#[derive(Component, Clone, Debug, serde::Serialize, serde::Deserialize)]
pub struct Thermal {
    /// °C
    pub temperature: Vec<f64>,
    /// m·c (J/K; 2D per m of thickness).
    pub capacity: Vec<f64>,
    /// Area exposed to the air (m²; 2D m per m of thickness), see [`exposure`].
    pub exposed_area: Vec<f64>,
    /// Particles held at their temperature (the platens of a conductivity test).
    pub fixed: Vec<bool>,
}

/// Energy bookkeeping (J; 2D per m of thickness) and the thermal clock.
#[derive(
    Resource, Clone, Copy, Debug, Default, PartialEq, serde::Serialize, serde::Deserialize,
)]
pub struct HeatLedger {
    /// Friction heat generated (χ times the friction work), everywhere.
    pub generated_j: f64,
    /// The part of it generated at tool–rock contacts.
    pub tool_contacts_j: f64,
    /// Heat given to the ambient air.
    pub convected_j: f64,
    /// Heat (above the initial temperature) carried off by tool nodes that wear cut away.
    pub worn_away_j: f64,
    /// Heat that particles held at a fixed temperature gave to the rest, and took from it.
    pub boundary_in_j: f64,
    pub boundary_out_j: f64,
    /// Mechanical steps per thermal step.
    pub interval: u64,
    pub thermal_steps: u64,
    /// Neighbour-list rebuild count and thermal step at the last exposure update.
    exposure_at: Option<(u64, u64)>,
}

impl HeatLedger {
    /// Thermal step length (s).
    pub fn thermal_dt(&self, clock: &SimClock) -> f64 {
        self.interval as f64 * clock.dt
    }
}

/// The thermal model. Build its tools' bodies with [`ToolThermal::build`], one per tool in
/// [`ToolOrder`].
pub struct HeatPlugin {
    pub parameters: HeatParameters,
    /// Thermal solid of each rock material id, with the calibrated conductivity.
    pub rock: Vec<ThermalSolid>,
    pub tools: Vec<ToolThermal>,
    /// Particles held at a temperature (°C).
    pub fixed: Vec<(usize, f64)>,
}

impl Physics for HeatPlugin {
    fn build(self, sim: &mut Simulation) {
        let p = self.parameters;
        let particles = sim.particles();
        let n = particles.len();
        let capacity: Vec<f64> = (0..n)
            .map(|i| particles.mass[i] * self.rock[particles.material[i] as usize].specific_heat)
            .collect();
        let mut thermal = Thermal {
            temperature: vec![p.initial_c; n],
            capacity,
            exposed_area: vec![0.0; n],
            fixed: vec![false; n],
        };
        for &(i, t) in &self.fixed {
            thermal.temperature[i] = t;
            thermal.fixed[i] = true;
        }
        let rock = RockThermal {
            conductivity: self.rock.iter().map(|s| s.conductivity).collect(),
            effusivity: self.rock.iter().map(|s| s.effusivity()).collect(),
        };
        let interval = thermal_interval(sim, &p, &rock, &thermal, &self.tools);
        let assembly = sim.assembly();
        sim.world.entity_mut(assembly).insert(thermal);
        let order = sim.world.resource::<ToolOrder>().0.clone();
        assert_eq!(order.len(), self.tools.len(), "one thermal body per tool");
        for (e, body) in order.into_iter().zip(self.tools) {
            let mut entity = sim.world.entity_mut(e);
            // A tool of elements conducts through its elements: its nodes must be them.
            if let Some(elements) = entity.get::<crate::tool_elements::ToolElements>() {
                assert_eq!(
                    elements.centres, body.nodes,
                    "a tool of elements needs a thermal body with one node per element"
                );
            }
            entity.insert(body);
        }
        sim.world.insert_resource(p);
        sim.world.insert_resource(rock);
        sim.world.insert_resource(HeatLedger {
            interval,
            ..HeatLedger::default()
        });
        sim.save_component::<Thermal>()
            .save_component::<ToolThermal>()
            .save_resource::<HeatLedger>()
            .rebuilt::<HeatParameters>()
            .rebuilt::<RockThermal>();
        sim.schedule.add_systems(
            (
                tool_contact_heat,
                wall_contact_heat.run_if(mechanics_running),
                thermal_step,
            )
                .chain()
                .in_set(Stage::Heat),
        );
    }
}

/// The mechanical steps between two thermal steps (see [`ThermalInterval`]).
fn thermal_interval(
    sim: &Simulation,
    p: &HeatParameters,
    rock: &RockThermal,
    thermal: &Thermal,
    tools: &[ToolThermal],
) -> u64 {
    let (safety, accuracy) = match p.interval {
        ThermalInterval::Every(n) => return n.max(1),
        ThermalInterval::Auto { safety, accuracy } => (safety, accuracy),
    };
    let dt = sim.clock().dt;
    let dim = *sim.world.resource::<Dimension>();
    let particles = sim.particles();
    let h = bond_conductances(dim, particles, sim.bonds(), rock);
    let mut sum_h = vec![0.0; particles.len()];
    sim.bonds().incidence.accumulate(&mut sum_h, |_, k, _| h[k]);
    let rock_relaxation = (0..particles.len())
        .filter(|&i| sum_h[i] > 0.0)
        .map(|i| thermal.capacity[i] / sum_h[i])
        .fold(f64::INFINITY, f64::min);
    let tool_relaxation = tools
        .iter()
        .map(|t| t.relaxation_time(p.tool_convection))
        .fold(f64::INFINITY, f64::min);
    let r_min = particles
        .radius
        .iter()
        .cloned()
        .fold(f64::INFINITY, f64::min);
    let speed = sim
        .tools()
        .iter()
        .map(|(t, f, _)| {
            t.motion.velocity.length()
                + t.motion.omega.abs()
                    * (t.origin - t.motion.center).length().max(f.surface.reach())
        })
        .fold(0.0, f64::max);
    let contact_time = if speed > 0.0 {
        r_min / speed
    } else {
        f64::INFINITY
    };
    let limit = (safety * rock_relaxation.min(tool_relaxation)).min(accuracy * contact_time);
    ((limit / dt).floor() as u64).clamp(1, MAX_INTERVAL)
}

/// Every conducting particle pair of `sim` (bonds, then unbonded candidates) with its
/// conductance (W/K), by the rules the thermal step uses; needs the thermal model.
pub fn pair_conductances(sim: &Simulation) -> Vec<(usize, usize, f64)> {
    let dim = *sim.world.resource::<Dimension>();
    let rock = sim.world.resource::<RockThermal>();
    let (p, bonds) = (sim.particles(), sim.bonds());
    let contacts = sim.contacts();
    let bond_pairs = bonds.list.iter().map(|b| (b.i, b.j));
    let contact_pairs = contacts.list.iter().map(|c| (c.i, c.j));
    let h = bond_conductances(dim, p, bonds, rock)
        .into_iter()
        .chain(contact_conductances(dim, p, contacts, rock));
    bond_pairs
        .chain(contact_pairs)
        .zip(h)
        .filter(|&(_, h)| h > 0.0)
        .map(|((i, j), h)| (i as usize, j as usize, h))
        .collect()
}

/// The conductance of every bond (W/K): intact bonds conduct through their cement
/// ([`conduction::BOND_RADIUS_RATIO`]), broken ones only while the particles touch.
fn bond_conductances(dim: Dimension, p: &Particles, bonds: &Bonds, rock: &RockThermal) -> Vec<f64> {
    use rayon::prelude::*;
    bonds
        .list
        .par_iter()
        .with_min_len(PAIRS_PER_TASK)
        .map(|b| pair_conductance(dim, p, rock, b.i as usize, b.j as usize, b.intact))
        .collect()
}

/// The conductance of every unbonded candidate pair (W/K), 0 unless they touch.
fn contact_conductances(
    dim: Dimension,
    p: &Particles,
    contacts: &Contacts,
    rock: &RockThermal,
) -> Vec<f64> {
    use rayon::prelude::*;
    contacts
        .list
        .par_iter()
        .with_min_len(PAIRS_PER_TASK)
        .map(|c| pair_conductance(dim, p, rock, c.i as usize, c.j as usize, false))
        .collect()
}

/// The conductance of particles i and j (W/K): through their overlap, or through the cement of
/// an intact bond (`cemented`) when that is wider.
fn pair_conductance(
    dim: Dimension,
    p: &Particles,
    rock: &RockThermal,
    i: usize,
    j: usize,
    cemented: bool,
) -> f64 {
    let (ri, rj) = (p.radius[i], p.radius[j]);
    let d = p.position[i].distance(p.position[j]);
    let mut a = overlap_radius(ri, rj, d);
    if cemented {
        a = a.max(conduction::BOND_RADIUS_RATIO * ri.min(rj));
    }
    let k = |m: u16| rock.conductivity[m as usize];
    particle_conductance(dim, (k(p.material[i]), ri), (k(p.material[j]), rj), a, d)
}

/// The share of a rock–rock pair's friction heat that particle `a` takes from its partner `b`:
/// e_a/(e_a + e_b), ½ between particles of one material.
fn rock_share(rock: &RockThermal, a: u16, b: u16) -> f64 {
    let (ea, eb) = (rock.effusivity[a as usize], rock.effusivity[b as usize]);
    ea / (ea + eb)
}

/// Adds heat `q` (J) to particle `i`, or to the boundary's account if it is held fixed.
fn heat_particle(thermal: &mut Thermal, ledger: &mut HeatLedger, i: usize, q: f64) {
    if thermal.fixed[i] {
        if q > 0.0 {
            ledger.boundary_out_j += q;
        } else {
            ledger.boundary_in_j -= q;
        }
    } else {
        thermal.temperature[i] += q / thermal.capacity[i];
    }
}

/// Heat stage, every step: friction heat and conduction at every tool contact of the step; with
/// the mechanics frozen ([`FrozenMechanics`]) the contacts of the last step conduct and make no
/// friction heat.
#[allow(clippy::too_many_arguments)]
pub fn tool_contact_heat(
    frozen: Option<Res<FrozenMechanics>>,
    clock: Res<SimClock>,
    dim: Res<Dimension>,
    params: Res<HeatParameters>,
    rock: Res<RockThermal>,
    mut ledger: ResMut<HeatLedger>,
    mut assembly: Query<(&Particles, &mut Thermal)>,
    mut tools: Query<(&ToolContacts, &mut ToolThermal), With<Tool>>,
) {
    // Frozen, the contacts of the last step do not slide.
    let chi = if frozen.is_some() { 0.0 } else { params.chi };
    for (particles, mut thermal) in &mut assembly {
        let thermal = &mut *thermal;
        for (contacts, mut body) in &mut tools {
            body.contact_nodes.clear();
            for rec in &contacts.records {
                let i = rec.particle as usize;
                let node = body.nearest_surface_node(rec.touch.body_point);
                body.contact_nodes.push(node as u32);
                let material = particles.material[i] as usize;
                let q = chi * rec.record.friction_work;
                let tool_share = match params.partition {
                    Partition::Effusivity => {
                        let (et, er) = (body.effusivity[node], rock.effusivity[material]);
                        et / (et + er)
                    }
                    Partition::ToolFraction(f) => f,
                };
                ledger.generated_j += q;
                ledger.tool_contacts_j += q;
                body.temperature[node] += tool_share * q / body.capacity[node];
                heat_particle(thermal, &mut ledger, i, (1.0 - tool_share) * q);
                let h = tool_conductance(
                    *dim,
                    (rock.conductivity[material], particles.radius[i]),
                    body.conductivity[node],
                    rec.touch.overlap,
                    0.5 * body.spacing,
                );
                let c_p = if thermal.fixed[i] {
                    f64::INFINITY
                } else {
                    thermal.capacity[i]
                };
                let flow = pair_exchange(
                    thermal.temperature[i],
                    c_p,
                    body.temperature[node],
                    body.capacity[node],
                    h,
                    clock.dt,
                );
                heat_particle(thermal, &mut ledger, i, -flow);
                body.temperature[node] += flow / body.capacity[node];
                let received = &mut body.received;
                received.heat_j[node] += tool_share * q + flow;
                received.conductance_j_per_k[node] += h * clock.dt;
                received.first_contact_s.get_or_insert(clock.time);
            }
        }
    }
}

/// Heat stage, every step: the friction heat of wall contacts goes to the particles (walls are
/// not thermal bodies).
pub fn wall_contact_heat(
    params: Res<HeatParameters>,
    mut ledger: ResMut<HeatLedger>,
    mut assembly: Query<&mut Thermal>,
    walls: Query<&WallContacts>,
) {
    for mut thermal in &mut assembly {
        for contacts in &walls {
            for (i, record) in &contacts.records {
                let q = params.chi * record.friction_work;
                if q > 0.0 {
                    ledger.generated_j += q;
                    heat_particle(&mut thermal, &mut ledger, *i as usize, q);
                }
            }
        }
    }
}

/// Heat stage, every N-th step: collects the rock–rock friction work, conducts inside the rock
/// and the tools and convects, over N·Δt.
#[allow(clippy::too_many_arguments)]
pub fn thermal_step(
    clock: Res<SimClock>,
    dim: Res<Dimension>,
    params: Res<HeatParameters>,
    rock: Res<RockThermal>,
    mut ledger: ResMut<HeatLedger>,
    mut assembly: Query<(
        &Particles,
        &mut Bonds,
        &mut Contacts,
        &NeighbourList,
        &mut Thermal,
    )>,
    mut tools: Query<&mut ToolThermal>,
) {
    if !clock.step.is_multiple_of(ledger.interval) {
        return;
    }
    let dt = ledger.thermal_dt(&clock);
    ledger.thermal_steps += 1;
    for (particles, mut bonds, mut contacts, neighbours, mut thermal) in &mut assembly {
        let thermal = &mut *thermal;
        collect_rock_friction(
            particles,
            &mut bonds,
            &mut contacts,
            &rock,
            &params,
            &mut ledger,
            thermal,
        );
        let due = ledger.exposure_at.is_none_or(|(rebuilds, at)| {
            rebuilds != neighbours.rebuilds && ledger.thermal_steps >= at + EXPOSURE_INTERVAL
        });
        if params.rock_convection > 0.0 && due {
            thermal.exposed_area =
                exposure::exposed_areas(*dim, &particles.position, &particles.radius);
            ledger.exposure_at = Some((neighbours.rebuilds, ledger.thermal_steps));
        }
        let network = [
            (
                bond_conductances(*dim, particles, &bonds, &rock),
                &bonds.incidence,
                Pairs::Bonds(&bonds),
            ),
            (
                contact_conductances(*dim, particles, &contacts, &rock),
                &contacts.incidence,
                Pairs::Contacts(&contacts),
            ),
        ];
        conduct_rock(&network, thermal, &params, &mut ledger, dt);
    }
    for mut body in &mut tools {
        body.conduct(&params, &mut ledger, dt);
    }
}

/// The pair list a conductance array belongs to, for the partner of a pair.
enum Pairs<'a> {
    Bonds(&'a Bonds),
    Contacts(&'a Contacts),
}

impl Pairs<'_> {
    #[inline]
    fn partner(&self, k: usize, side: u32) -> usize {
        let (i, j) = match self {
            Pairs::Bonds(b) => (b.list[k].i, b.list[k].j),
            Pairs::Contacts(c) => (c.list[k].i, c.list[k].j),
        };
        (if side == 0 { j } else { i }) as usize
    }
}

/// Moves the friction work the rock–rock pairs accumulated since the last thermal step into
/// the particles, χ of it as heat, shared by [`rock_share`].
fn collect_rock_friction(
    particles: &Particles,
    bonds: &mut Bonds,
    contacts: &mut Contacts,
    rock: &RockThermal,
    params: &HeatParameters,
    ledger: &mut HeatLedger,
    thermal: &mut Thermal,
) {
    let m = &particles.material;
    let mut heat = vec![0.0; particles.len()];
    for (records, incidence, pairs) in [
        (&bonds.records, &bonds.incidence, Pairs::Bonds(bonds)),
        (
            &contacts.records,
            &contacts.incidence,
            Pairs::Contacts(contacts),
        ),
    ] {
        incidence.accumulate(&mut heat, |i, k, side| {
            let other = pairs.partner(k, side);
            params.chi * records[k].friction_work * rock_share(rock, m[i], m[other])
        });
    }
    for w in contacts.released.drain(..) {
        let (i, j) = (w.i as usize, w.j as usize);
        let s = rock_share(rock, m[i], m[j]);
        heat[i] += params.chi * w.work * s;
        heat[j] += params.chi * w.work * (1.0 - s);
    }
    for r in bonds.records.iter_mut().chain(contacts.records.iter_mut()) {
        r.friction_work = 0.0;
    }
    for (i, &q) in heat.iter().enumerate() {
        if q != 0.0 {
            ledger.generated_j += q;
            heat_particle(thermal, ledger, i, q);
        }
    }
}

/// Explicit conduction through the pair networks and convection over `dt`, in as many equal
/// sub-steps as stability and accuracy need (each at most `substep_fraction`·min C/(ΣH + hA)).
fn conduct_rock(
    network: &[(Vec<f64>, &Incidence, Pairs<'_>)],
    thermal: &mut Thermal,
    params: &HeatParameters,
    ledger: &mut HeatLedger,
    dt: f64,
) {
    let n = thermal.temperature.len();
    let h_air = params.rock_convection;
    let mut sum_h: Vec<f64> = thermal.exposed_area.iter().map(|a| h_air * a).collect();
    for (h, incidence, _) in network {
        incidence.accumulate(&mut sum_h, |_, k, _| h[k]);
    }
    let relaxation = (0..n)
        .filter(|&i| !thermal.fixed[i] && sum_h[i] > 0.0)
        .map(|i| thermal.capacity[i] / sum_h[i])
        .fold(f64::INFINITY, f64::min);
    let substeps = (dt / (params.substep_fraction * relaxation))
        .ceil()
        .max(1.0) as usize;
    let h_dt = dt / substeps as f64;
    let mut inflow = vec![0.0; n];
    for _ in 0..substeps {
        inflow.iter_mut().for_each(|q| *q = 0.0);
        let t = &thermal.temperature;
        for (h, incidence, pairs) in network {
            incidence.accumulate(&mut inflow, |i, k, side| {
                h[k] * (t[pairs.partner(k, side)] - t[i])
            });
        }
        for (i, q) in inflow.iter().enumerate() {
            let convected =
                h_air * thermal.exposed_area[i] * (thermal.temperature[i] - params.ambient_c);
            ledger.convected_j += convected * h_dt;
            heat_particle(thermal, ledger, i, (q - convected) * h_dt);
        }
    }
}

impl ToolThermal {
    /// The shortest relaxation time C/(ΣH + hA) of the body's nodes (s).
    pub fn relaxation_time(&self, h_air: f64) -> f64 {
        let sum_h = self.link_sums(h_air);
        (0..self.nodes.len())
            .filter(|&n| sum_h[n] > 0.0)
            .map(|n| self.capacity[n] / sum_h[n])
            .fold(f64::INFINITY, f64::min)
    }

    fn link_sums(&self, h_air: f64) -> Vec<f64> {
        let mut sum: Vec<f64> = self.surface_area.iter().map(|a| h_air * a).collect();
        for &(a, b, h) in &self.links {
            sum[a as usize] += h;
            sum[b as usize] += h;
        }
        sum
    }

    /// Conduction between the nodes and convection from the surface nodes over `dt`.
    fn conduct(&mut self, params: &HeatParameters, ledger: &mut HeatLedger, dt: f64) {
        let h_air = params.tool_convection;
        let substeps = (dt / (params.substep_fraction * self.relaxation_time(h_air)))
            .ceil()
            .max(1.0) as usize;
        let h_dt = dt / substeps as f64;
        let mut inflow = vec![0.0; self.nodes.len()];
        for _ in 0..substeps {
            inflow.iter_mut().for_each(|q| *q = 0.0);
            for &(a, b, h) in &self.links {
                let q = h * (self.temperature[b as usize] - self.temperature[a as usize]);
                inflow[a as usize] += q;
                inflow[b as usize] -= q;
            }
            for (node, q) in inflow.iter().enumerate() {
                let convected =
                    h_air * self.surface_area[node] * (self.temperature[node] - params.ambient_c);
                ledger.convected_j += convected * h_dt;
                self.temperature[node] += (q - convected) * h_dt / self.capacity[node];
            }
        }
    }
}

/// Heat stored in the rock and the tools above the initial temperature (J), the particles held
/// fixed left out.
pub fn stored_heat(sim: &Simulation) -> f64 {
    heat_above(sim, sim.world.resource::<HeatParameters>().initial_c)
}

/// Σ C·(T − `reference_c`) over the particles not held fixed and every tool node (J).
fn heat_above(sim: &Simulation, reference_c: f64) -> f64 {
    let Some(thermal) = sim.world.get::<Thermal>(sim.assembly()) else {
        return 0.0;
    };
    let rock: f64 = (0..thermal.temperature.len())
        .filter(|&i| !thermal.fixed[i])
        .map(|i| thermal.capacity[i] * (thermal.temperature[i] - reference_c))
        .sum();
    let tools: f64 = sim
        .world
        .resource::<ToolOrder>()
        .0
        .iter()
        .filter_map(|&e| sim.world.get::<ToolThermal>(e))
        .map(|b| b.stored_above(reference_c))
        .sum();
    rock + tools
}

/// The energy balance: |generated + in − out − stored − convected − worn away| /
/// (generated + in), the boundary terms those of particles held at a fixed temperature, the
/// worn-away heat that of tool nodes removed by reshaping. When less heat than the
/// temperatures can resolve has been made (ε·ΣC·T in kelvin: a few picojoules for a
/// centimetre block), the residual is measured against that resolution instead.
pub fn balance_error(sim: &Simulation) -> f64 {
    const ABSOLUTE_ZERO_C: f64 = -273.15;
    let l = sim.world.resource::<HeatLedger>();
    let resolution = f64::EPSILON * heat_above(sim, ABSOLUTE_ZERO_C);
    let scale = (l.generated_j + l.boundary_in_j).max(resolution);
    if scale == 0.0 {
        return 0.0;
    }
    let residual = l.generated_j + l.boundary_in_j
        - l.boundary_out_j
        - stored_heat(sim)
        - l.convected_j
        - l.worn_away_j;
    residual.abs() / scale
}

/// The highest particle temperature (°C).
pub fn rock_peak(thermal: &Thermal) -> f64 {
    thermal
        .temperature
        .iter()
        .cloned()
        .fold(f64::NEG_INFINITY, f64::max)
}
