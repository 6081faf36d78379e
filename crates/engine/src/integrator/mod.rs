//! Kick–drift–kick leapfrog with hierarchical block time steps (SPEC §6).
//!
//! A base step Δ_0 is divided into 2^max_rung ticks; a particle on rung r
//! takes steps of 2^(max_rung − r) ticks. At the start of its step a particle
//! is kicked by half its step with the acceleration of its latest force
//! evaluation, then drifts on a straight line (positions are computed from
//! its reference position when needed, never stepped for everyone), and at
//! the end of its step its forces are evaluated, it is kicked by the second
//! half, takes a new rung and (within the base step) starts its next step.
//! Rungs change only where a particle is synchronised: deeper at any end of
//! its step, shallower only where the new step divides the time.
//!
//! A sub-step touches its active particles only: they are listed per rung,
//! marked on the tree, and the tree is not rebuilt: its cells drift (see
//! `tree::Drift`), and kicks update the cells above each kicked particle. The
//! tree is rebuilt when at least `rebuild_fraction` of the gas is active, and
//! at the end of every base step, where all particles are synchronised and
//! the diagnostics are taken.
//!
//! The star and planets ("bodies") interact with everything by direct
//! summation, outside the tree; pairs with the star are softened with the
//! star's own length (SPEC §3). Gas–gas gravity goes through the tree.
//!
//! A planet may be held on a fixed circular orbit about the star (SPEC
//! §8.11): it pulls the gas and the star as any body does, and its
//! acceleration is evaluated (it sets its rung) but never applied: wherever
//! its position is read (force evaluations, the ends of its steps) it is the
//! star's position at that time plus the orbit's, and where it would be
//! kicked its velocity is set to the star's plus the orbit's.
//!
//! Every per-particle quantity is gathered in a fixed order and every update
//! of shared bookkeeping is sequential, so results do not depend on the
//! number of threads, and a run resumed from the state between two base
//! steps continues with the same bits.

mod evaluate;
mod state;

use std::time::Instant;

use rayon::prelude::*;

pub use state::{CircularOrbit, GasFields, Motion};

use crate::ensure_argument;
use crate::eos::{Cooling, Eos};
use crate::error::{EngineError, Result};
use crate::gravity::check_theta;
use crate::neighbours::NeighbourLists;
use crate::particles::PointMasses;
use crate::slots::{for_each_active, ActiveSlots, MIN_PARALLEL_SLOTS};
use crate::sph::SphParams;
use crate::timestep::Criterion::{
    self, Acceleration, BaseStep, Courant, Energy, NeighbourLimiter, Planets, Synchronisation,
};
use crate::timestep::{
    acceleration_limit, courant_limit, energy_limit, rung_for_limit, rung_step,
    shallowest_synchronised, tightest,
};
use crate::tree::{ActiveMarks, Drift, Tree, DEFAULT_BUCKET_SIZE};

/// Deepest rung the tick arithmetic allows.
pub const MAX_RUNG_LIMIT: u8 = 30;

/// The physics of a run.
#[derive(Clone, Debug, PartialEq)]
pub struct Physics {
    /// Gas–gas gravity on or off (bodies always pull and are pulled).
    pub self_gravity: bool,
    /// Every particle kept in the plane z = 0.
    pub two_d: bool,
    /// Equation of state; tables and cooling are read at positions relative
    /// to the star (to the origin without one): give them centred on zero.
    pub eos: Eos,
    pub cooling: Cooling,
    /// Cooling floor: the temperature table (R in AU, T in K) u may not cool below.
    pub cooling_floor: Option<(Vec<f64>, Vec<f64>)>,
    /// T = kelvin_per_c2 · c_iso² (see `eos`).
    pub kelvin_per_c2: f64,
    pub sph: SphParams,
}

/// The numerical parameters of the integration.
#[derive(Clone, Debug, PartialEq)]
pub struct Numerics {
    /// Opening angle of the gravity tree (radians).
    pub theta: f64,
    /// Acceleration criterion η_accel: dt ≤ η_accel √(ε/|a|).
    pub eta_accel: f64,
    /// Courant factor η_courant.
    pub eta_courant: f64,
    /// Base step Δ_0 (code units).
    pub base_step: f64,
    /// Deepest rung allowed.
    pub max_rung: u8,
    /// Rebuild the tree on a sub-step where at least this fraction of the gas is active.
    pub rebuild_fraction: f64,
}

impl Numerics {
    pub fn check(&self) -> Result<()> {
        check_theta(self.theta)?;
        for (name, value) in [
            ("eta_accel", self.eta_accel),
            ("eta_courant", self.eta_courant),
            ("base_step", self.base_step),
        ] {
            ensure_argument!(
                value.is_finite() && value > 0.0,
                name,
                "{value} is not allowed (expected finite and > 0)"
            );
        }
        ensure_argument!(
            self.max_rung <= MAX_RUNG_LIMIT,
            "max_rung",
            "{} is not allowed (expected 0..={MAX_RUNG_LIMIT})",
            self.max_rung
        );
        ensure_argument!(
            self.rebuild_fraction.is_finite() && self.rebuild_fraction >= 0.0,
            "rebuild_fraction",
            "{} is not allowed (expected >= 0)",
            self.rebuild_fraction
        );
        Ok(())
    }
}

/// Wall time per part of the work and the counts that go with it.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Profile {
    pub gravity_s: f64,
    pub neighbours_s: f64,
    pub hydro_s: f64,
    pub tree_s: f64,
    pub bookkeeping_s: f64,
    /// Active-particle force evaluations.
    pub updates: u64,
    pub sub_steps: u64,
    pub rebuilds: u64,
    /// Particles whose criteria asked for a step below the deepest rung's.
    pub clamped: u64,
    /// Rung assignments (one per update) by new rung and by the criterion
    /// that set it, columns in the order of `Criterion::ALL`.
    pub rung_criteria: Vec<[u64; Criterion::ALL.len()]>,
}

/// A particle's rung assignment at the end of a step, recorded when
/// `System::record_rungs` is on.
#[derive(Clone, Debug, PartialEq)]
pub struct RungChange {
    /// Tick of the base step (of 2^max_rung) and the base step's index.
    pub tick: u64,
    pub base_step: u64,
    pub id: i64,
    pub old: u8,
    pub new: u8,
    /// The step its criteria allowed (code units).
    pub limit: f64,
}

/// Totals of one synchronised state (code units).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Diagnostics {
    pub time: f64,
    pub kinetic: f64,
    pub potential: f64,
    pub thermal: f64,
    pub momentum: [f64; 3],
    pub angular_momentum: [f64; 3],
    /// Particles per rung (gas and bodies together).
    pub rung_counts: Vec<u64>,
    pub profile: Profile,
    pub wall_s: f64,
}

/// What a base step changes of the state that outlasts it: the tree and
/// everything else built from the particles is built anew at the start of
/// every base step, before it is read.
struct BeforeStep {
    gas: Motion,
    gas_fields: GasFields,
    bodies: Motion,
    profile: Profile,
    rung_log_len: Option<usize>,
}

/// The whole state of a simulation between base steps, and the machinery that advances it.
pub struct System {
    pub physics: Physics,
    pub numerics: Numerics,
    pub gas: Motion,
    pub gas_fields: GasFields,
    /// The star (first, when `has_star`) and the planets.
    pub bodies: Motion,
    pub has_star: bool,
    /// One entry per body: the circular orbit a fixed-orbit planet is held on.
    pub fixed_orbits: Vec<Option<CircularOrbit>>,
    /// Simulated time (code units) and base steps done.
    pub time: f64,
    pub base_steps: u64,
    pub profile: Profile,
    pub rung_log: Option<Vec<RungChange>>,
    tree: Tree,
    drift: Drift,
    marks: ActiveMarks,
    /// Upper bound on 2h within each node.
    reach_max: Vec<f64>,
    /// Gas slots by rung.
    by_rung: Vec<Vec<u32>>,
    gravity_out: Vec<([f64; 3], f64)>,
    /// Neighbour lists of the gas evaluated last, in the order it was given.
    neighbours: NeighbourLists,
    prediction: evaluate::Prediction,
}

impl System {
    /// A system whose forces and rungs are evaluated now, at `time`.
    pub fn new(
        gas: Motion,
        thermal: Vec<f64>,
        bodies: Motion,
        has_star: bool,
        physics: Physics,
        numerics: Numerics,
        time: f64,
    ) -> Result<System> {
        let free = vec![false; bodies.len()];
        System::with_fixed_orbits(gas, thermal, bodies, has_star, &free, physics, numerics, time)
    }

    /// As `new`, with the bodies whose `fixed_orbit` entry is true held on
    /// the circular orbit about the star through their position at `time`
    /// (SPEC §8.11): radius a = their distance from the star in its plane,
    /// Ω = sqrt(G (M_* + M_p)/a³) in the sense of their motion about the
    /// star. Their velocity is set to the star's plus the orbit's now.
    #[allow(clippy::too_many_arguments)]
    pub fn with_fixed_orbits(
        gas: Motion,
        thermal: Vec<f64>,
        bodies: Motion,
        has_star: bool,
        fixed_orbit: &[bool],
        physics: Physics,
        numerics: Numerics,
        time: f64,
    ) -> Result<System> {
        let gas_fields = GasFields::new(thermal);
        let mut system =
            System::assemble(gas, gas_fields, bodies, has_star, physics, numerics, time, 0)?;
        system.fix_orbits(fixed_orbit)?;
        let all_gas = ActiveSlots::all(system.gas.len());
        let all_bodies: Vec<usize> = (0..system.bodies.len()).collect();
        system.rebuild(0.0);
        system.evaluate(0.0, &all_gas, &all_bodies, true)?;
        system.assign_rungs(0, &all_gas, &all_bodies);
        system.index_rungs();
        Ok(system)
    }

    /// A system from a synchronised state written between base steps (a
    /// checkpoint): nothing is recomputed, so it continues with the same bits.
    #[allow(clippy::too_many_arguments)]
    pub fn restore(
        gas: Motion,
        gas_fields: GasFields,
        bodies: Motion,
        fixed_orbits: Vec<Option<CircularOrbit>>,
        has_star: bool,
        physics: Physics,
        numerics: Numerics,
        time: f64,
        base_steps: u64,
    ) -> Result<System> {
        let mut system = System::assemble(
            gas, gas_fields, bodies, has_star, physics, numerics, time, base_steps,
        )?;
        let n = system.bodies.len();
        ensure_argument!(
            fixed_orbits.len() == n,
            "fixed_orbit",
            "{} entries but the bodies are {n}",
            fixed_orbits.len()
        );
        for (k, orbit) in fixed_orbits.iter().enumerate() {
            if let Some(orbit) = orbit {
                system.check_fixable(k)?;
                orbit.check(system.bodies.id[k])?;
            }
        }
        system.fixed_orbits = fixed_orbits;
        ensure_argument!(
            system
                .gas
                .rung
                .iter()
                .chain(&system.bodies.rung)
                .all(|&r| r <= system.numerics.max_rung),
            "rung",
            "a rung exceeds max_rung = {}",
            system.numerics.max_rung
        );
        system.rebuild(0.0);
        system.index_rungs();
        Ok(system)
    }

    #[allow(clippy::too_many_arguments)]
    fn assemble(
        mut gas: Motion,
        mut gas_fields: GasFields,
        mut bodies: Motion,
        has_star: bool,
        physics: Physics,
        numerics: Numerics,
        time: f64,
        base_steps: u64,
    ) -> Result<System> {
        numerics.check()?;
        physics.eos.check()?;
        physics.cooling.check()?;
        ensure_argument!(
            physics.kelvin_per_c2.is_finite() && physics.kelvin_per_c2 > 0.0,
            "kelvin_per_c2",
            "{} is not allowed (expected > 0)",
            physics.kelvin_per_c2
        );
        ensure_argument!(time.is_finite(), "time", "{time} is not allowed (expected finite)");
        gas.check("gas")?;
        bodies.check("bodies")?;
        ensure_argument!(!has_star || !bodies.is_empty(), "bodies", "has_star but no body given");
        ensure_argument!(gas.len() + bodies.len() > 0, "gas", "no particles given");
        if !gas.is_empty() {
            physics.sph.check(gas.len())?;
        }
        let n = gas.len();
        for (name, column) in gas_fields.columns_mut() {
            ensure_argument!(
                column.len() == n,
                "gas",
                "{name} has {} entries but id has {n}",
                column.len()
            );
        }
        if let Some(i) = gas_fields.thermal.iter().position(|t| !(t.is_finite() && *t >= 0.0)) {
            ensure_argument!(
                false,
                "gas",
                "particle {} has temperature or internal energy {} (expected >= 0)",
                gas.id[i],
                gas_fields.thermal[i]
            );
        }
        if physics.two_d {
            for family in [&mut gas, &mut bodies] {
                for i in 0..family.len() {
                    family.position[i][2] = 0.0;
                    family.velocity[i][2] = 0.0;
                    family.acceleration[i][2] = 0.0;
                }
            }
        }
        for family in [&mut gas, &mut bodies] {
            family.reference_time = vec![0.0; family.len()];
            family.kick_time = vec![0.0; family.len()];
        }
        let bodies_len = bodies.len();
        let empty = Tree::build(PointMasses { position: &[], mass: &[], softening: &[] }, 1);
        let drift = Drift::fit(&empty, &[], 0.0);
        let marks = ActiveMarks::new(&empty);
        let by_rung = vec![Vec::new(); numerics.max_rung as usize + 1];
        Ok(System {
            physics,
            numerics,
            gas,
            gas_fields,
            bodies,
            has_star,
            fixed_orbits: vec![None; bodies_len],
            time,
            base_steps,
            profile: Profile::default(),
            rung_log: None,
            tree: empty,
            drift,
            marks,
            reach_max: Vec::new(),
            by_rung,
            gravity_out: Vec::new(),
            neighbours: NeighbourLists::default(),
            prediction: evaluate::Prediction::default(),
        })
    }

    /// Refuses a fixed orbit for body `k` unless it is a planet of a system with a star.
    fn check_fixable(&self, k: usize) -> Result<()> {
        ensure_argument!(
            self.has_star,
            "fixed_orbit",
            "body {} cannot keep a fixed orbit without a star (expected has_star)",
            self.bodies.id[k]
        );
        ensure_argument!(
            k != 0,
            "fixed_orbit",
            "body {} is the star (expected only planets on fixed orbits)",
            self.bodies.id[k]
        );
        Ok(())
    }

    /// Holds the bodies flagged in `fixed_orbit` on their circular orbits
    /// through their present state (see `with_fixed_orbits`).
    fn fix_orbits(&mut self, fixed_orbit: &[bool]) -> Result<()> {
        let n = self.bodies.len();
        ensure_argument!(
            fixed_orbit.len() == n,
            "fixed_orbit",
            "{} entries but the bodies are {n}",
            fixed_orbit.len()
        );
        for k in (0..n).filter(|&k| fixed_orbit[k]) {
            self.check_fixable(k)?;
            let b = &self.bodies;
            let (x, v) = (b.position[k], b.velocity[k]);
            let (xs, vs) = (b.position[0], b.velocity[0]);
            let orbit = CircularOrbit::through(
                b.id[k],
                [x[0] - xs[0], x[1] - xs[1], x[2] - xs[2]],
                [v[0] - vs[0], v[1] - vs[1], v[2] - vs[2]],
                b.mass[0],
                b.mass[k],
                self.time,
            )?;
            let (dx, dv) = orbit.relative_state(self.time);
            self.bodies.position[k] = [xs[0] + dx[0], xs[1] + dx[1], xs[2] + dx[2]];
            self.bodies.velocity[k] = [vs[0] + dv[0], vs[1] + dv[1], vs[2] + dv[2]];
            self.fixed_orbits[k] = Some(orbit);
        }
        Ok(())
    }

    /// Keeps a log of every rung change from now on (for tests and inspection).
    pub fn record_rungs(&mut self) {
        self.rung_log = Some(Vec::new());
    }

    fn ticks(&self) -> u64 {
        1u64 << self.numerics.max_rung
    }

    /// Moves every gas particle to time `t` (its reference), rebuilds the
    /// tree there and reorders the gas into the tree's order.
    fn rebuild(&mut self, t: f64) {
        let start = Instant::now();
        let gas = &mut self.gas;
        gas.move_to_reference(t);
        let particles =
            PointMasses { position: &gas.position, mass: &gas.mass, softening: &gas.softening };
        let tree = Tree::build(particles, DEFAULT_BUCKET_SIZE);
        gas.permute(&tree.order);
        self.gas_fields.permute(&tree.order);
        let reach: Vec<f64> = self.gas_fields.h.iter().map(|h| 2.0 * h).collect();
        self.reach_max = tree.max_per_node(&reach);
        self.drift = Drift::fit(&tree, &gas.velocity, t);
        self.marks = ActiveMarks::new(&tree);
        // Same length: kept (each sub-step writes the entries it reads).
        self.gravity_out.resize(tree.len(), ([0.0; 3], 0.0));
        self.tree = tree;
        self.profile.rebuilds += 1;
        self.profile.tree_s += start.elapsed().as_secs_f64();
    }

    /// Lists the gas slots of every rung anew (after a rebuild reordered them).
    fn index_rungs(&mut self) {
        for list in &mut self.by_rung {
            list.clear();
        }
        for (slot, &rung) in self.gas.rung.iter().enumerate() {
            self.by_rung[rung as usize].push(slot as u32);
        }
    }

    /// Advances one base step; returns the diagnostics at its end.
    pub fn advance(&mut self) -> Result<Diagnostics> {
        Ok(self.advance_unless(|_| false)?.expect("a base step that is never stopped ends"))
    }

    /// As `advance`, but `stop` is asked before every sub-step, given the
    /// fraction of the base step done: once it says true the base step is
    /// abandoned and the system put back as it was before it (None is
    /// returned), so that a long base step can be interrupted at once and the
    /// run continued later with the same bits.
    pub fn advance_unless(
        &mut self,
        mut stop: impl FnMut(f64) -> bool,
    ) -> Result<Option<Diagnostics>> {
        let before_step = BeforeStep {
            gas: self.gas.clone(),
            gas_fields: self.gas_fields.clone(),
            bodies: self.bodies.clone(),
            profile: self.profile.clone(),
            rung_log_len: self.rung_log.as_ref().map(Vec::len),
        };
        // Abandoned or failed, the base step leaves the system as it found it,
        // so that the run can be inspected, checkpointed or continued.
        match self.base_step(&mut stop) {
            Ok(Some(diagnostics)) => Ok(Some(diagnostics)),
            Ok(None) => {
                self.put_back(before_step);
                Ok(None)
            }
            Err(error) => {
                self.put_back(before_step);
                Err(error)
            }
        }
    }

    /// Returns the system to its state before an abandoned base step.
    fn put_back(&mut self, before: BeforeStep) {
        self.gas = before.gas;
        self.gas_fields = before.gas_fields;
        self.bodies = before.bodies;
        self.profile = before.profile;
        if let (Some(log), Some(len)) = (&mut self.rung_log, before.rung_log_len) {
            log.truncate(len);
        }
    }

    /// The base step of `advance_unless`: None when `stop` ended it early.
    fn base_step(&mut self, stop: &mut impl FnMut(f64) -> bool) -> Result<Option<Diagnostics>> {
        let wall = Instant::now();
        let before = self.profile.clone();
        let ticks = self.ticks();
        let max_rung = self.numerics.max_rung;
        let all_gas = ActiveSlots::all(self.gas.len());
        let all_bodies: Vec<usize> = (0..self.bodies.len()).collect();
        for i in 0..self.gas.len() {
            self.gas.reference_time[i] = 0.0;
        }
        for i in 0..self.bodies.len() {
            self.bodies.reference_time[i] = 0.0;
        }
        self.open_steps(0.0, &all_gas, &all_bodies, None);
        self.rebuild(0.0);
        self.index_rungs();
        let mut tick = 0u64;
        loop {
            if stop(tick as f64 / ticks as f64) {
                return Ok(None);
            }
            let deepest = self.deepest_rung();
            let step = ticks >> deepest;
            tick = (tick / step + 1) * step;
            let t = self.numerics.base_step * (tick as f64) / (ticks as f64);
            let last = tick == ticks;
            let shallowest = shallowest_synchronised(tick, max_rung);
            let mut active = self.active_gas(shallowest);
            let active_bodies: Vec<usize> =
                (0..self.bodies.len()).filter(|&k| self.bodies.rung[k] >= shallowest).collect();
            let full = last
                || (active.len() as f64) >= self.numerics.rebuild_fraction * self.gas.len() as f64;
            if full && !self.gas.is_empty() {
                self.rebuild(t);
                self.index_rungs();
                active = self.active_gas(shallowest);
            }
            self.evaluate(t, &active, &active_bodies, full)?;
            let closing = self.close_steps(t, &active, &active_bodies);
            self.assign_rungs(tick, &active, &active_bodies);
            if !last {
                self.open_steps(t, &active, &active_bodies, Some(&closing));
            }
            let start = Instant::now();
            for list in &mut self.by_rung[shallowest as usize..] {
                list.clear();
            }
            for &s in active.iter() {
                self.by_rung[self.gas.rung[s as usize] as usize].push(s);
            }
            self.profile.bookkeeping_s += start.elapsed().as_secs_f64();
            self.profile.sub_steps += 1;
            if last {
                break;
            }
        }
        self.time += self.numerics.base_step;
        self.base_steps += 1;
        let mut diagnostics = self.diagnostics();
        diagnostics.profile = self.profile.since(&before);
        diagnostics.wall_s = wall.elapsed().as_secs_f64();
        Ok(Some(diagnostics))
    }

    fn deepest_rung(&self) -> u8 {
        let gas = self.by_rung.iter().rposition(|l| !l.is_empty()).unwrap_or(0) as u8;
        self.bodies.rung.iter().copied().fold(gas, u8::max)
    }

    /// Gas slots on rung `shallowest` or deeper, in slot order.
    fn active_gas(&self, shallowest: u8) -> ActiveSlots {
        let mut active = self.by_rung[shallowest as usize..].concat();
        // The lists are each in slot order: a merge of sorted runs, which
        // the stable sort (of each thread's part, then of the parts) finds and merges.
        active.par_sort();
        ActiveSlots::new(active)
    }

    /// Position of the star at `t` (the origin without one).
    fn star_position(&self, t: f64) -> [f64; 3] {
        if self.has_star {
            self.bodies.position_at(0, t)
        } else {
            [0.0; 3]
        }
    }

    /// Position of body `k` at `t` of the base step: a fixed-orbit body's
    /// is the star's plus its orbit's, every other body's its drift.
    pub(super) fn body_position_at(&self, k: usize, t: f64) -> [f64; 3] {
        match &self.fixed_orbits[k] {
            Some(orbit) => {
                let star = self.star_position(t);
                let (dx, _) = orbit.relative_state(self.time + t);
                [star[0] + dx[0], star[1] + dx[1], star[2] + dx[2]]
            }
            None => self.bodies.position_at(k, t),
        }
    }

    /// Kicks by half of each particle's step: velocities, and the internal
    /// energy of adiabatic gas (with cooling and the cap). Returns the
    /// velocity change of each gas particle, in the order given.
    fn kick(&mut self, t: f64, gas: &ActiveSlots, bodies: &[usize]) -> Vec<[f64; 3]> {
        let base = self.numerics.base_step;
        let two_d = self.physics.two_d;
        let centre = self.star_position(t);
        let adiabatic = self.physics.eos.is_adiabatic();
        let u_max = self.physics.eos.internal_energy_max(self.physics.kelvin_per_c2);
        let gamma = match self.physics.eos {
            Eos::Adiabatic { gamma } | Eos::AdiabaticCapped { gamma, .. } => gamma,
            _ => 5.0 / 3.0,
        };
        let rung = &self.gas.rung;
        let half_step = |s: usize| 0.5 * rung_step(base, rung[s]);
        let acceleration = &self.gas.acceleration;
        let kicks: Vec<[f64; 3]> = gas
            .par_iter()
            .with_min_len(MIN_PARALLEL_SLOTS)
            .map(|&s| {
                let (a, half) = (acceleration[s as usize], half_step(s as usize));
                [a[0] * half, a[1] * half, if two_d { 0.0 } else { a[2] * half }]
            })
            .collect();
        for_each_active(&mut self.gas.velocity, gas, |k, v| {
            for c in 0..3 {
                v[c] += kicks[k][c];
            }
        });
        if adiabatic {
            let (physics, motion, du_dt) = (&self.physics, &self.gas, &self.gas_fields.du_dt);
            for_each_active(&mut self.gas_fields.thermal, gas, |k, thermal| {
                let s = gas[k] as usize;
                let half = half_step(s);
                let x = motion.position_at(s, t);
                let relative = [x[0] - centre[0], x[1] - centre[1], x[2] - centre[2]];
                let mut u = *thermal + du_dt[s] * half;
                if physics.cooling != Cooling::None {
                    let floor = physics.cooling_floor.as_ref().map_or(0.0, |(r, temp)| {
                        Eos::profile_temperature(r, temp, [0.0; 3], relative)
                            / ((gamma - 1.0) * physics.kelvin_per_c2)
                    });
                    u = physics.cooling.cooled(relative, u, half, floor);
                }
                if let Some(cap) = u_max {
                    u = u.min(cap);
                }
                *thermal = non_negative(u);
            });
        }
        for &k in bodies {
            if self.fixed_orbits[k].is_some() {
                continue;
            }
            let half = 0.5 * rung_step(base, self.bodies.rung[k]);
            let a = self.bodies.acceleration[k];
            let v = &mut self.bodies.velocity[k];
            v[0] += a[0] * half;
            v[1] += a[1] * half;
            if !two_d {
                v[2] += a[2] * half;
            }
        }
        // Fixed orbits after the star's kick: the star's velocity plus the
        // orbit's (at a closing kick, where the star is synchronised with
        // them, their velocity at t).
        for &k in bodies {
            if let Some(orbit) = &self.fixed_orbits[k] {
                let vs = self.bodies.velocity[0];
                let (_, dv) = orbit.relative_state(self.time + t);
                self.bodies.velocity[k] = [vs[0] + dv[0], vs[1] + dv[1], vs[2] + dv[2]];
            }
        }
        kicks
    }

    /// Opening half kicks at `t`: the particles start a step of their rung.
    /// `closing`: the velocity changes of their closing half kicks at `t`
    /// (`close_steps`), reported to the drifting tree with these as one
    /// kick; None at the start of a base step, where the tree is rebuilt.
    fn open_steps(
        &mut self,
        t: f64,
        gas: &ActiveSlots,
        bodies: &[usize],
        closing: Option<&[[f64; 3]]>,
    ) {
        let start = Instant::now();
        let opening = self.kick(t, gas, bodies);
        if let Some(closing) = closing {
            let dv: Vec<[f64; 3]> = closing
                .iter()
                .zip(opening)
                .map(|(close, open)| [close[0] + open[0], close[1] + open[1], close[2] + open[2]])
                .collect();
            self.drift.kick_all(&self.tree, gas, &dv, &self.gas.velocity, t);
        }
        for_each_active(&mut self.gas.kick_time, gas, |_, kick_time| *kick_time = t);
        for &k in bodies {
            self.bodies.kick_time[k] = t;
        }
        self.profile.bookkeeping_s += start.elapsed().as_secs_f64();
    }

    /// Closing half kicks at `t`: the particles end their step there.
    /// Returns the gas particles' velocity changes (`open_steps` reports
    /// them to the drifting tree; after the last sub-step of a base step the
    /// tree is rebuilt instead).
    fn close_steps(&mut self, t: f64, gas: &ActiveSlots, bodies: &[usize]) -> Vec<[f64; 3]> {
        let start = Instant::now();
        self.gas.move_to_reference_in(gas, t);
        // In order: the star (first) is at t before the fixed orbits are placed about it.
        for &k in bodies {
            self.bodies.position[k] = self.body_position_at(k, t);
            self.bodies.reference_time[k] = t;
        }
        let kicks = self.kick(t, gas, bodies);
        self.profile.bookkeeping_s += start.elapsed().as_secs_f64();
        kicks
    }

    /// New rungs at `tick` from the criteria of SPEC §6, the neighbour
    /// limiter (from the neighbours' rungs before this update) and the
    /// synchronisation rule.
    fn assign_rungs(&mut self, tick: u64, gas: &[u32], bodies: &[usize]) {
        let start = Instant::now();
        let n = &self.numerics;
        let sph = &self.physics.sph;
        let shallowest = shallowest_synchronised(tick, n.max_rung);
        let adiabatic = self.physics.eos.is_adiabatic();
        let f = &self.gas_fields;
        let limits: Vec<(f64, Criterion)> = gas
            .par_iter()
            .map(|&s| {
                let s = s as usize;
                let h = f.h[s];
                let energy =
                    if adiabatic { energy_limit(f.thermal[s], f.du_dt[s]) } else { f64::INFINITY };
                tightest(&[
                    (acceleration_limit(n.eta_accel, h, self.gas.acceleration[s]), Acceleration),
                    (
                        courant_limit(
                            n.eta_courant,
                            h,
                            f.sound_speed[s],
                            sph.alpha,
                            sph.beta,
                            f.mu_max[s],
                        ),
                        Courant,
                    ),
                    (energy, Energy),
                    (n.base_step, BaseStep),
                ])
            })
            .collect();
        let neighbour_rungs = self.neighbour_rung_max(gas);
        let logging = self.rung_log.is_some();
        let mut changes = Vec::new();
        for (k, &s) in gas.iter().enumerate() {
            let s = s as usize;
            let (limit, criterion) = limits[k];
            let needed = rung_for_limit(limit, n.base_step, n.max_rung);
            if rung_step(n.base_step, needed) > limit {
                self.profile.clamped += 1;
            }
            let limited = needed.max(neighbour_rungs[k].saturating_sub(2));
            let new = limited.max(shallowest);
            let set_by = if new > limited {
                Synchronisation
            } else if limited > needed {
                NeighbourLimiter
            } else {
                criterion
            };
            self.profile.count_rung(new, set_by);
            if logging {
                changes.push((self.gas.id[s], self.gas.rung[s], new, limit));
            }
            self.gas.rung[s] = new;
        }
        // The star last: it takes at least the deepest rung of the planets,
        // whose pull makes all of its acceleration's variation (integrated
        // heliocentrically, as the reference code did, it would be on theirs).
        let mut order: Vec<usize> = bodies.to_vec();
        if self.has_star && order.first() == Some(&0) {
            order.rotate_left(1);
        }
        for k in order {
            let limit = acceleration_limit(
                n.eta_accel,
                self.bodies.softening[k],
                self.bodies.acceleration[k],
            )
            .min(n.base_step);
            let own = rung_for_limit(limit, n.base_step, n.max_rung);
            if rung_step(n.base_step, own) > limit {
                self.profile.clamped += 1;
            }
            let mut needed = own;
            if self.has_star && k == 0 {
                needed = self.bodies.rung[1..].iter().copied().fold(needed, u8::max);
            }
            let new = needed.max(shallowest);
            let set_by = if new > needed {
                Synchronisation
            } else if needed > own {
                Planets
            } else if limit < n.base_step {
                Acceleration
            } else {
                BaseStep
            };
            self.profile.count_rung(new, set_by);
            if logging {
                changes.push((self.bodies.id[k], self.bodies.rung[k], new, limit));
            }
            self.bodies.rung[k] = new;
        }
        if let Some(log) = &mut self.rung_log {
            for (id, old, new, limit) in changes {
                log.push(RungChange { tick, base_step: self.base_steps, id, old, new, limit });
            }
        }
        self.profile.bookkeeping_s += start.elapsed().as_secs_f64();
    }

    /// Totals of the synchronised state.
    fn diagnostics(&self) -> Diagnostics {
        let mut d = Diagnostics { time: self.time, ..Diagnostics::default() };
        d.rung_counts = vec![0; self.numerics.max_rung as usize + 1];
        for family in [&self.gas, &self.bodies] {
            for i in 0..family.len() {
                let (m, x, v) = (family.mass[i], family.position[i], family.velocity[i]);
                d.kinetic += 0.5 * m * (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]);
                d.potential += 0.5 * m * family.potential[i];
                for c in 0..3 {
                    d.momentum[c] += m * v[c];
                }
                d.angular_momentum[0] += m * (x[1] * v[2] - x[2] * v[1]);
                d.angular_momentum[1] += m * (x[2] * v[0] - x[0] * v[2]);
                d.angular_momentum[2] += m * (x[0] * v[1] - x[1] * v[0]);
                d.rung_counts[family.rung[i] as usize] += 1;
            }
        }
        let adiabatic = self.physics.eos.is_adiabatic();
        for i in 0..self.gas.len() {
            // Isothermal gas: the thermal energy of a monatomic ideal gas at its temperature.
            let u = if adiabatic {
                self.gas_fields.thermal[i]
            } else {
                1.5 * self.gas_fields.temperature[i] / self.physics.kelvin_per_c2
            };
            d.thermal += self.gas.mass[i] * u;
        }
        d
    }

    /// Reports particles with a non-finite position, velocity or acceleration
    /// (and, for gas, smoothing length or thermal variable): up to ten of them,
    /// each with its id, the quantity that went bad, its position and h.
    fn check_finite(&self, t: f64, gas: &[u32], bodies: &[usize]) -> Result<()> {
        let mut bad = Vec::new();
        for &s in gas {
            let s = s as usize;
            let (h, thermal) = (self.gas_fields.h[s], self.gas_fields.thermal[s]);
            let motion =
                (self.gas.position_at(s, t), self.gas.velocity[s], self.gas.acceleration[s]);
            let quantity = non_finite_motion(motion).or(if !(h.is_finite() && h > 0.0) {
                Some("smoothing length")
            } else if !thermal.is_finite() {
                Some("thermal variable")
            } else {
                None
            });
            if let Some(quantity) = quantity {
                bad.push(format!(
                    "gas id {} ({quantity}) at {:?} AU, h = {h:.4e} AU",
                    self.gas.id[s], self.gas.position[s]
                ));
            }
        }
        for &k in bodies {
            let b = &self.bodies;
            let motion = (self.body_position_at(k, t), b.velocity[k], b.acceleration[k]);
            if let Some(quantity) = non_finite_motion(motion) {
                bad.push(format!("body id {} ({quantity}) at {:?} AU", b.id[k], b.position[k]));
            }
        }
        if bad.is_empty() {
            return Ok(());
        }
        let shown = bad.len().min(10);
        Err(EngineError::NumericalBreakdown {
            report: format!(
                "{} particles became non-finite at t = {} (code units), {} into base step {}: {}{}",
                bad.len(),
                self.time + t,
                t,
                self.base_steps + 1,
                bad[..shown].join("; "),
                if bad.len() > shown { "; ..." } else { "" }
            ),
        })
    }
}

/// The first of position, velocity and acceleration that is not finite, by name.
fn non_finite_motion(
    (position, velocity, acceleration): ([f64; 3], [f64; 3], [f64; 3]),
) -> Option<&'static str> {
    let finite = |v: [f64; 3]| v.iter().all(|c| c.is_finite());
    [("position", position), ("velocity", velocity), ("acceleration", acceleration)]
        .into_iter()
        .find(|&(_, v)| !finite(v))
        .map(|(name, _)| name)
}

/// `u` with negative values (and −0) raised to +0 and a NaN kept (`f64::max`
/// would turn it into 0 and hide a breakdown that `check_finite` must report).
pub(crate) fn non_negative(u: f64) -> f64 {
    if u <= 0.0 {
        0.0
    } else {
        u
    }
}

impl Profile {
    /// The counts accumulated since `earlier`.
    fn since(&self, earlier: &Profile) -> Profile {
        Profile {
            gravity_s: self.gravity_s - earlier.gravity_s,
            neighbours_s: self.neighbours_s - earlier.neighbours_s,
            hydro_s: self.hydro_s - earlier.hydro_s,
            tree_s: self.tree_s - earlier.tree_s,
            bookkeeping_s: self.bookkeeping_s - earlier.bookkeeping_s,
            updates: self.updates - earlier.updates,
            sub_steps: self.sub_steps - earlier.sub_steps,
            rebuilds: self.rebuilds - earlier.rebuilds,
            clamped: self.clamped - earlier.clamped,
            rung_criteria: self
                .rung_criteria
                .iter()
                .enumerate()
                .map(|(rung, counts)| {
                    let before = earlier.rung_criteria.get(rung).copied().unwrap_or_default();
                    std::array::from_fn(|c| counts[c] - before[c])
                })
                .collect(),
        }
    }

    /// Counts one rung assignment.
    fn count_rung(&mut self, rung: u8, set_by: Criterion) {
        let rung = rung as usize;
        if self.rung_criteria.len() <= rung {
            self.rung_criteria.resize(rung + 1, [0; Criterion::ALL.len()]);
        }
        self.rung_criteria[rung][set_by as usize] += 1;
    }
}

#[cfg(test)]
mod tests {
    use super::non_negative;

    #[test]
    fn non_negative_raises_negatives_to_zero_and_keeps_a_nan() {
        assert_eq!(non_negative(-1.5), 0.0);
        assert_eq!(non_negative(-0.0).to_bits(), 0.0f64.to_bits());
        assert_eq!(non_negative(2.5), 2.5);
        assert!(non_negative(f64::NAN).is_nan());
    }
}
