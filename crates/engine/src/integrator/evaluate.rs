//! Forces on the active particles of one sub-step: smoothing lengths,
//! neighbours, density and the equation of state, hydro forces, tree gravity
//! among the gas, and the direct pull between bodies and everything.
//!
//! Inactive particles enter as they are predicted for the time of the
//! sub-step: positions on their drift lines, velocities extrapolated from
//! the middle of their step with their latest acceleration, and their
//! density, pressure and smoothing length from their latest evaluation.

use std::cell::RefCell;
use std::sync::atomic::AtomicU32;
use std::sync::atomic::Ordering::Relaxed;
use std::time::Instant;

use rayon::prelude::*;

use super::{non_negative, System, MAX_RUNG_LIMIT};
use crate::error::Result;
use crate::gravity::field_on_targets;
use crate::kernel::softened_pair;
use crate::neighbours::{
    bounding_box, kth_neighbour_distance_near, kth_smallest_near, mutual_ball, CandidateLists,
    NearbyParticles, NeighbourLists, BOX_MARGIN,
};
use crate::pair_sum::{PairSums, SourceSlice};
use crate::slots::{for_each_active, for_each_active2, ActiveSlots, MIN_PARALLEL_SLOTS};
use crate::sph::balsara_factor;
use crate::sph::pairs::{density_at, force_on, GasView, PairState};
use crate::timestep::rung_step;
use crate::tree::{point_box_distance2, AtReference, AtTime, Frame, Tree};

/// The radius, per previous smoothing length, within which a particle's new
/// 2h is sought first: 1.05 × its previous 2h. The few that outgrow it in a
/// sub-step are searched again, with the groups they reach (measured at
/// 1e5: 2.2 gathers 8 % more for nothing, 2.0 is outgrown by most).
const SEARCH_RADIUS_PER_H: f64 = 2.1;

/// What the search of one group's active gas found: each particle's h and
/// the candidates for its neighbour list (slots and squared distances),
/// and the slots whose n-th neighbour lay beyond their search radius (their
/// candidates left empty).
struct GroupFound {
    h: Vec<f64>,
    candidates: CandidateLists,
    outgrown: Vec<u32>,
}

/// The particles near one search group (`NearbyParticles`), where the frame puts
/// them, and the squared distances within one particle's search radius.
#[derive(Default)]
struct GroupSearch {
    gathered: NearbyParticles,
    distances: Vec<f64>,
}

impl GroupSearch {
    /// Adds to `found` h of slot `s` of the group (half the distance to its
    /// k-th nearest neighbour) and, when that neighbour lies within
    /// `radius`, the candidates for its neighbour list; beyond, h from a
    /// widening search (and `s` is listed as outgrown).
    fn smoothing_and_candidates<F: Frame>(
        &mut self,
        frame: &F,
        s: usize,
        radius: f64,
        k: usize,
        found: &mut GroupFound,
    ) {
        self.gathered.within_either_reach(
            frame.position(s),
            radius,
            &mut found.candidates.open_mut(),
        );
        // The squared distances within `radius`, the particle itself left
        // out, compacted without a branch.
        let (slots, distances) = found.candidates.open();
        self.distances.resize(slots.len(), 0.0);
        let mut inside = 0;
        for (&b, &d2) in slots.iter().zip(distances) {
            self.distances[inside] = d2;
            inside += (b as usize != s && d2 < radius * radius) as usize;
        }
        let h = if radius > 0.0 && inside >= k {
            // The previous 2h, near the new one: where the k-th is sought from.
            let previous_reach = radius / (0.5 * SEARCH_RADIUS_PER_H);
            let within = &mut self.distances[..inside];
            let kth = kth_smallest_near(within, k, previous_reach * previous_reach);
            found.candidates.close();
            0.5 * kth.sqrt()
        } else {
            found.outgrown.push(s as u32);
            found.candidates.close_empty();
            0.5 * kth_neighbour_distance_near(frame, s, k, radius, &mut self.distances)
        };
        found.h.push(h);
    }
}

/// Room reserved per particle for its candidates (about 50 at the usual 32
/// neighbours), so that a group's list rarely grows while it is filled.
const CANDIDATES_PER_PARTICLE: usize = 64;

thread_local! {
    /// Each thread's scratch space for the groups it searches, kept from one
    /// sub-step to the next (it holds no result).
    static SEARCH: RefCell<GroupSearch> = RefCell::default();
}

/// Most particles in a node whose active gas is searched together: a few
/// buckets, where the walks saved outweigh the longer scans (measured
/// against one bucket, 32 and 128).
const SEARCH_GROUP_SIZE: usize = 64;

/// The node whose active gas is searched together with `slot`: the largest
/// above its leaf of at most `SEARCH_GROUP_SIZE` particles.
fn search_node(tree: &Tree, slot: u32) -> usize {
    let mut id = tree.leaf_of_slot[slot as usize] as usize;
    while id != 0 && tree.nodes[tree.parent[id] as usize].count() <= SEARCH_GROUP_SIZE {
        id = tree.parent[id] as usize;
    }
    id
}

/// The active gas (in slot order) split by search node: a node owns a
/// contiguous run of slots, so each group is one run.
fn search_groups<'a>(tree: &Tree, gas: &'a [u32]) -> Vec<&'a [u32]> {
    let mut groups = Vec::new();
    let mut rest = gas;
    while let Some(&first) = rest.first() {
        let node = search_node(tree, first);
        let end = tree.nodes[node].end;
        let (group, tail) = rest.split_at(rest.partition_point(|&s| s < end));
        groups.push(group);
        rest = tail;
    }
    groups
}

/// Most particles outgrowing their search radius in one sub-step that are
/// told apart group by group (`reached_by_outgrown`); beyond, as at the
/// first evaluation of a run, every group's lists are gathered anew.
const OUTGROWN_CHECKED: usize = 64;

/// True when the candidates of `group` may miss a neighbour: some particle
/// of `outgrown` (whose new 2h exceeds the reach its candidates were
/// gathered with) lies within its new 2h of the group's box, or there are
/// too many of them to check. Any other pair within 2 max(h_a, h_b) lies
/// within the reach of one of the two as gathered.
fn reached_by_outgrown<F: Frame>(frame: &F, group: &[u32], outgrown: &[u32], h: &[f64]) -> bool {
    if outgrown.is_empty() {
        return false;
    }
    if outgrown.len() > OUTGROWN_CHECKED {
        return true;
    }
    let members_box = bounding_box(group.iter().map(|&s| frame.position(s as usize)));
    outgrown.iter().any(|&b| {
        let reach = 2.0 * h[b as usize];
        point_box_distance2(frame.position(b as usize), members_box)
            < reach * reach * (1.0 + BOX_MARGIN)
    })
}

/// Runs `$body` with `$frame` bound to the gas tree as fitted, or drifted to `$t`.
macro_rules! with_frame {
    ($system:expr, $t:expr, $fitted:expr, $frame:ident => $body:expr) => {
        if $fitted {
            let $frame = &AtReference(&$system.tree);
            $body
        } else {
            let $frame = &$system.drifted($t);
            $body
        }
    };
}

/// Positions and velocities of the gas at the time of a sub-step, written
/// for the particles the SPH sums will read (slot order; the others hold
/// whatever an earlier sub-step left). `stamp[s] == current` marks those
/// written for the present one; the thread that sets it writes them.
#[derive(Default)]
pub(super) struct Prediction {
    position: Vec<[f64; 3]>,
    velocity: Vec<[f64; 3]>,
    stamp: Vec<AtomicU32>,
    current: u32,
}

impl Prediction {
    /// Starts a sub-step of `n` gas particles: nothing is marked written.
    fn begin(&mut self, n: usize) {
        if self.stamp.len() != n || self.current == u32::MAX {
            *self = Prediction {
                position: vec![[0.0; 3]; n],
                velocity: vec![[0.0; 3]; n],
                stamp: (0..n).map(|_| AtomicU32::new(0)).collect(),
                current: 0,
            };
        }
        self.current += 1;
    }

    /// True for the one caller that first marks `slot` written in this sub-step.
    #[inline]
    fn claim(&self, slot: usize) -> bool {
        let stamp = &self.stamp[slot];
        stamp.load(Relaxed) != self.current && stamp.swap(self.current, Relaxed) != self.current
    }
}

/// Where the threads of `predict_neighbourhood` write the predictions: each
/// slot by the one thread that claimed it.
struct PredictionRows {
    position: *mut [f64; 3],
    velocity: *mut [f64; 3],
}

// SAFETY: the rows are written only at slots claimed (`Prediction::claim`),
// each by one thread, and read only after every thread has finished.
unsafe impl Sync for PredictionRows {}

/// The gas as the SPH sums see it at one time, read from where
/// `predict_neighbourhood` wrote it: a particle is predicted once per
/// sub-step, not once per pair.
struct GasPrediction<'a> {
    position: &'a [[f64; 3]],
    velocity: &'a [[f64; 3]],
    mass: &'a [f64],
    h: &'a [f64],
}

impl GasView for GasPrediction<'_> {
    #[inline]
    fn position(&self, s: usize) -> [f64; 3] {
        self.position[s]
    }
    #[inline]
    fn velocity(&self, s: usize) -> [f64; 3] {
        self.velocity[s]
    }
    #[inline]
    fn mass(&self, s: usize) -> f64 {
        self.mass[s]
    }
    #[inline]
    fn h(&self, s: usize) -> f64 {
        self.h[s]
    }
}

/// Results of the force phase for one active particle: acceleration (hydro,
/// tree and bodies), potential, du/dt and μ_max.
struct ForceRow {
    acceleration: [f64; 3],
    potential: f64,
    du_dt: f64,
    mu_max: f64,
}

/// Results of the density phase for one active particle.
struct DensityRow {
    rho: f64,
    div_v: f64,
    curl_v: f64,
    pressure: f64,
    sound_speed: f64,
    temperature: f64,
    balsara: f64,
}

impl System {
    /// The view of the SPH sums, once `predict_neighbourhood` has run.
    fn prepared(&self) -> GasPrediction<'_> {
        let p = &self.prediction;
        GasPrediction {
            position: &p.position,
            velocity: &p.velocity,
            mass: &self.gas.mass,
            h: &self.gas_fields.h,
        }
    }

    /// Predicts, at `t`, the active gas `gas` and every particle on its
    /// neighbour lists into `prediction`: positions on their drift lines,
    /// velocities extrapolated from the middle of their step with their
    /// latest acceleration.
    fn predict_neighbourhood(
        &mut self,
        t: f64,
        gas: &[u32],
        fitted: bool,
        neighbours: &NeighbourLists,
    ) {
        let mut p = std::mem::take(&mut self.prediction);
        p.begin(self.gas.len());
        let mut half_step = [0.0; MAX_RUNG_LIMIT as usize + 1];
        for (rung, half) in half_step.iter_mut().enumerate() {
            *half = 0.5 * rung_step(self.numerics.base_step, rung as u8);
        }
        let g = &self.gas;
        let rows =
            PredictionRows { position: p.position.as_mut_ptr(), velocity: p.velocity.as_mut_ptr() };
        let (claims, rows) = (&p, &rows);
        with_frame!(self, t, fitted, frame => {
            let predict = |b: usize| {
                if claims.claim(b) {
                    let since_middle = t - g.kick_time[b] - half_step[g.rung[b] as usize];
                    let (v, a) = (g.velocity[b], g.acceleration[b]);
                    // SAFETY: b is a gas slot (below the rows' length, `begin`),
                    // claimed by this thread alone (see `PredictionRows`).
                    unsafe {
                        rows.position.add(b).write(frame.position(b));
                        rows.velocity.add(b).write(std::array::from_fn(|c| v[c] + a[c] * since_middle));
                    }
                }
            };
            gas.par_iter().with_min_len(MIN_PARALLEL_SLOTS).for_each(|&b| predict(b as usize));
            neighbours.parts().par_iter().for_each(|part| {
                for &b in part {
                    predict(b as usize);
                }
            });
        });
        self.prediction = p;
    }

    /// The gas tree drifted to `t`: particles on straight lines from their
    /// reference positions, cells moved by the drift fitted at the rebuild.
    fn drifted(&self, t: f64) -> AtTime<'_> {
        AtTime {
            tree: &self.tree,
            drift: &self.drift,
            time: t,
            reference_position: &self.gas.position,
            reference_time: &self.gas.reference_time,
            velocity: &self.gas.velocity,
        }
    }

    /// Evaluates forces (and, for gas, h, density and the thermal state) of
    /// the given gas slots and bodies at time `t` of the base step; `fitted`
    /// when the tree was built at `t`.
    pub(super) fn evaluate(
        &mut self,
        t: f64,
        gas: &ActiveSlots,
        bodies: &[usize],
        fitted: bool,
    ) -> Result<()> {
        let body_positions: Vec<[f64; 3]> =
            (0..self.bodies.len()).map(|k| self.body_position_at(k, t)).collect();
        if !gas.is_empty() {
            // The previous lists are read only by `assign_rungs`, after these are
            // set: dropped now, they are not held beside the new ones and their
            // candidates (at the first sub-step every particle's).
            self.neighbours = NeighbourLists::default();
            let start = Instant::now();
            self.marks.mark(&self.tree, gas);
            self.profile.tree_s += start.elapsed().as_secs_f64();
            let neighbours = self.neighbour_phase(t, gas, fitted);
            let start = Instant::now();
            self.predict_neighbourhood(t, gas, fitted, &neighbours);
            self.profile.hydro_s += start.elapsed().as_secs_f64();
            self.density_phase(t, gas, &body_positions, &neighbours);
            self.force_phase(t, gas, fitted, &body_positions, &neighbours);
            self.neighbours = neighbours;
        }
        if !bodies.is_empty() {
            let start = Instant::now();
            self.body_forces(t, bodies, fitted, &body_positions);
            self.profile.gravity_s += start.elapsed().as_secs_f64();
        }
        self.profile.updates += (gas.len() + bodies.len()) as u64;
        self.check_finite(t, gas, bodies)
    }

    /// h of the active gas (half the distance to the n-th nearest neighbour)
    /// and the neighbour lists of SPEC §4 (r_ab < 2 max(h_a, h_b)), from one
    /// tree walk per search group (`search_node`) holding active gas in the
    /// usual case.
    ///
    /// Each particle needs everyone within its search radius
    /// (`SEARCH_RADIUS_PER_H` × its previous h, which its new 2h nearly always
    /// stays within) or within that multiple of their own h: once every new h
    /// is known, that set holds the whole list. The walk of a group gathers
    /// what may be so for any of its particles (near the box of its active
    /// members), and each picks its own. A
    /// particle whose n-th neighbour lies beyond its search radius is found
    /// by a widening search, and then the lists of the groups it may reach
    /// are gathered anew with the new h (two walks per particle, as without
    /// this shortcut). Either way the lists and h are the same bits.
    fn neighbour_phase(&mut self, t: f64, gas: &[u32], fitted: bool) -> NeighbourLists {
        let start = Instant::now();
        let k = self.physics.sph.n_neighbours;
        let previous = &self.gas_fields.h;
        let reach_max = &self.reach_max;
        let (tree, scale) = (&self.tree, 0.5 * SEARCH_RADIUS_PER_H);
        // The active gas of each search group is searched together: one walk finds
        // what may lie within reach of any of them, then each picks its own.
        let groups = search_groups(tree, gas);
        let found: Vec<GroupFound> = with_frame!(self, t, fitted, frame => groups
            .par_iter()
            .map(|&group| SEARCH.with_borrow_mut(|search| {
                let group_reach =
                    group.iter().map(|&s| SEARCH_RADIUS_PER_H * previous[s as usize]).fold(0.0, f64::max);
                search.gathered.gather(frame, group, group_reach, scale, previous, reach_max);
                // Without a previous h (the first evaluation) no candidate is
                // found, every particle being searched anew: no room is kept for them.
                let room = if group_reach > 0.0 { group.len() * CANDIDATES_PER_PARTICLE } else { 0 };
                let mut found = GroupFound {
                    h: Vec::with_capacity(group.len()),
                    candidates: CandidateLists::with_capacity(group.len(), room),
                    outgrown: Vec::new(),
                };
                for &s in group {
                    let radius = SEARCH_RADIUS_PER_H * previous[s as usize];
                    search.smoothing_and_candidates(frame, s as usize, radius, k, &mut found);
                }
                found
            }))
            .collect());
        let outgrown: Vec<u32> =
            found.iter().flat_map(|group| group.outgrown.iter().copied()).collect();
        for (&s, h) in gas.iter().zip(found.iter().flat_map(|group| &group.h)) {
            self.gas_fields.h[s as usize] = *h;
            for id in self.tree.ancestors(s as usize) {
                if self.reach_max[id] >= 2.0 * h {
                    break;
                }
                self.reach_max[id] = 2.0 * h;
            }
        }
        // A slice, not the Vec: through the Vec, the list loop reloads its
        // pointer and length after every store (lists built 2x slower).
        let h: &[f64] = &self.gas_fields.h;
        let reach_max = &self.reach_max;
        let by_group: Vec<NeighbourLists> = with_frame!(self, t, fitted, frame => found
            .par_iter()
            .zip(&groups)
            .map_init(<(Vec<_>, NeighbourLists)>::default, |(near, scratch), (found, &group)| {
                if reached_by_outgrown(frame, group, &outgrown, h) {
                    // Grown in the thread's scratch, kept in exactly the room the
                    // lists take (grown in place, they would hold up to twice that).
                    scratch.clear();
                    for &s in group {
                        mutual_ball(frame, s as usize, h, reach_max, near);
                        scratch.push(near.iter().map(|&(b, _)| b));
                    }
                    scratch.compact_copy()
                } else {
                    found.candidates.lists(|i| {
                        let h_a = h[group[i] as usize];
                        move |b, d2| {
                            let reach = 2.0 * h_a.max(h[b as usize]);
                            d2 < reach * reach
                        }
                    })
                }
            })
            .collect());
        let lists = NeighbourLists::concat(by_group);
        self.profile.neighbours_s += start.elapsed().as_secs_f64();
        lists
    }

    /// Density, ∇·v, |∇×v|, the thermal state and the Balsara factor of the
    /// active gas from its neighbour lists.
    fn density_phase(
        &mut self,
        t: f64,
        gas: &ActiveSlots,
        body_positions: &[[f64; 3]],
        neighbours: &NeighbourLists,
    ) {
        let start = Instant::now();
        let centre = if self.has_star { body_positions[0] } else { [0.0; 3] };
        let physics = &self.physics;
        let adiabatic = physics.eos.is_adiabatic();
        let view = self.prepared();
        let rows: Vec<DensityRow> = gas
            .par_iter()
            .enumerate()
            .map(|(i, &s)| {
                let s = s as usize;
                let [rho, div_v, curl_v] = density_at(&view, s, neighbours.get(i));
                let x = view.position(s);
                let relative = [x[0] - centre[0], x[1] - centre[1], x[2] - centre[2]];
                let thermal = if adiabatic {
                    let since_middle = t
                        - self.gas.kick_time[s]
                        - 0.5 * rung_step(self.numerics.base_step, self.gas.rung[s]);
                    non_negative(
                        self.gas_fields.thermal[s] + self.gas_fields.du_dt[s] * since_middle,
                    )
                } else {
                    self.gas_fields.thermal[s]
                };
                let state = physics.eos.state(relative, rho, thermal, physics.kelvin_per_c2);
                let h = self.gas_fields.h[s];
                DensityRow {
                    rho,
                    div_v,
                    curl_v,
                    pressure: state.pressure,
                    sound_speed: state.sound_speed,
                    temperature: state.temperature,
                    balsara: balsara_factor(&physics.sph, div_v, curl_v, state.sound_speed, h),
                }
            })
            .collect();
        let f = &mut self.gas_fields;
        for_each_active2(&mut f.rho, &mut f.div_v, gas, |k, rho, div_v| {
            (*rho, *div_v) = (rows[k].rho, rows[k].div_v);
        });
        for_each_active2(&mut f.curl_v, &mut f.pressure, gas, |k, curl_v, pressure| {
            (*curl_v, *pressure) = (rows[k].curl_v, rows[k].pressure);
        });
        for_each_active2(&mut f.sound_speed, &mut f.temperature, gas, |k, c, temperature| {
            (*c, *temperature) = (rows[k].sound_speed, rows[k].temperature);
        });
        for_each_active(&mut f.balsara, gas, |k, balsara| *balsara = rows[k].balsara);
        self.profile.hydro_s += start.elapsed().as_secs_f64();
    }

    /// Pull of the bodies (at `body_positions`) on a gas particle at `x` with softening `eps`.
    fn pull_of_bodies(
        &self,
        x: [f64; 3],
        eps: f64,
        body_positions: &[[f64; 3]],
    ) -> ([f64; 3], f64) {
        let mut acc = [0.0; 3];
        let mut potential = 0.0;
        for (k, xb) in body_positions.iter().enumerate() {
            let pair_eps = self.pair_softening_with_body(k, eps);
            let d = [x[0] - xb[0], x[1] - xb[1], x[2] - xb[2]];
            let (factor, phi) = softened_pair(d[0] * d[0] + d[1] * d[1] + d[2] * d[2], pair_eps);
            let m = self.bodies.mass[k];
            for c in 0..3 {
                acc[c] -= m * factor * d[c];
            }
            potential += m * phi;
        }
        (acc, potential)
    }

    /// Softening of a pair of body `k` and a particle of softening `eps`:
    /// the star's own length for the star (SPEC §3), the mean otherwise.
    #[inline]
    fn pair_softening_with_body(&self, k: usize, eps: f64) -> f64 {
        if self.has_star && k == 0 {
            self.bodies.softening[0]
        } else {
            0.5 * (eps + self.bodies.softening[k])
        }
    }

    /// Hydro forces, du/dt and μ_max of the active gas, with gravity.
    fn force_phase(
        &mut self,
        t: f64,
        gas: &ActiveSlots,
        fitted: bool,
        body_positions: &[[f64; 3]],
        neighbours: &NeighbourLists,
    ) {
        let start = Instant::now();
        let mut tree_field = std::mem::take(&mut self.gravity_out);
        if self.physics.self_gravity {
            let theta = self.numerics.theta;
            let marks = &self.marks;
            with_frame!(self, t, fitted, frame => field_on_targets(frame, theta, Some(marks), &mut tree_field));
        }
        let position = &self.prediction.position;
        let pulls: Vec<([f64; 3], f64)> = gas
            .par_iter()
            .map(|&s| {
                let s = s as usize;
                self.pull_of_bodies(position[s], self.gas.softening[s], body_positions)
            })
            .collect();
        self.profile.gravity_s += start.elapsed().as_secs_f64();
        let start = Instant::now();
        let adiabatic = self.physics.eos.is_adiabatic();
        let f = &self.gas_fields;
        let state = PairState {
            rho: &f.rho,
            pressure: &f.pressure,
            sound_speed: &f.sound_speed,
            balsara: &f.balsara,
        };
        let sph = &self.physics.sph;
        let view = self.prepared();
        let (self_gravity, two_d) = (self.physics.self_gravity, self.physics.two_d);
        let rows: Vec<ForceRow> = gas
            .par_iter()
            .enumerate()
            .map(|(k, &s)| {
                let s = s as usize;
                let (hydro_acc, du_dt, mu_max) =
                    force_on(&view, s, neighbours.get(k), state, sph, adiabatic);
                let (body_acc, body_potential) = pulls[k];
                let (tree_acc, tree_potential) =
                    if self_gravity { tree_field[s] } else { ([0.0; 3], 0.0) };
                let mut acceleration = [0.0; 3];
                for c in 0..3 {
                    acceleration[c] = hydro_acc[c] + tree_acc[c] + body_acc[c];
                }
                if two_d {
                    acceleration[2] = 0.0;
                }
                ForceRow { acceleration, potential: tree_potential + body_potential, du_dt, mu_max }
            })
            .collect();
        let (g, f) = (&mut self.gas, &mut self.gas_fields);
        for_each_active2(
            &mut g.acceleration,
            &mut g.potential,
            gas,
            |k, acceleration, potential| {
                (*acceleration, *potential) = (rows[k].acceleration, rows[k].potential);
            },
        );
        for_each_active2(&mut f.du_dt, &mut f.mu_max, gas, |k, du_dt, mu_max| {
            (*du_dt, *mu_max) = (rows[k].du_dt, rows[k].mu_max);
        });
        self.gravity_out = tree_field;
        self.profile.hydro_s += start.elapsed().as_secs_f64();
    }

    /// Gravity on the active bodies from all gas (at its predicted positions)
    /// and the other bodies, by direct summation.
    fn body_forces(&mut self, t: f64, bodies: &[usize], fitted: bool, body_positions: &[[f64; 3]]) {
        let n = self.gas.len();
        let positions: Vec<[f64; 3]> = with_frame!(self, t, fitted, frame => (0..n).into_par_iter().map(|s| frame.position(s)).collect());
        let column = |c: usize| positions.par_iter().map(|x| x[c]).collect::<Vec<f64>>();
        let (x, y, z) = (column(0), column(1), column(2));
        // The star's pairs all take its own softening: a column of it, when the star is active.
        let star_active = self.has_star && bodies.contains(&0);
        let star_softening =
            if star_active { vec![self.bodies.softening[0]; n] } else { Vec::new() };
        let results: Vec<([f64; 3], f64)> = bodies
            .par_iter()
            .map(|&k| {
                let xk = body_positions[k];
                let eps = self.bodies.softening[k];
                let is_star = self.has_star && k == 0;
                let softening = if is_star { &star_softening } else { &self.gas.softening };
                let mut lanes = PairSums::default();
                let sources = SourceSlice { x: &x, y: &y, z: &z, mass: &self.gas.mass, softening };
                lanes.add(xk, eps, sources);
                let (mut acc, mut potential) = lanes.total();
                for (j, xj) in body_positions.iter().enumerate() {
                    if j == k {
                        continue;
                    }
                    let pair_eps =
                        if is_star { eps } else { self.pair_softening_with_body(j, eps) };
                    let d = [xk[0] - xj[0], xk[1] - xj[1], xk[2] - xj[2]];
                    let (factor, phi) =
                        softened_pair(d[0] * d[0] + d[1] * d[1] + d[2] * d[2], pair_eps);
                    let m = self.bodies.mass[j];
                    for c in 0..3 {
                        acc[c] -= m * factor * d[c];
                    }
                    potential += m * phi;
                }
                (acc, potential)
            })
            .collect();
        for (&k, (mut acc, potential)) in bodies.iter().zip(results) {
            if self.physics.two_d {
                acc[2] = 0.0;
            }
            self.bodies.acceleration[k] = acc;
            self.bodies.potential[k] = potential;
        }
    }

    /// Deepest rung among the neighbours of each of the given gas slots
    /// (their lists from the latest evaluation of the same slots).
    pub(super) fn neighbour_rung_max(&self, gas: &[u32]) -> Vec<u8> {
        if self.neighbours.len() != gas.len() {
            return vec![0; gas.len()];
        }
        let rung = &self.gas.rung;
        (0..gas.len())
            .into_par_iter()
            .map(|i| self.neighbours.get(i).iter().map(|&b| rung[b as usize]).max().unwrap_or(0))
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::eos::{Cooling, Eos};
    use crate::integrator::{Motion, Physics};
    use crate::neighbours::distance2;
    use crate::test_fixtures::{standard_numerics, standard_sph};

    /// Gas from 1 to 5 AU, H/R = 0.05, on circular orbits about a star,
    /// placed by additive recurrences (no random generator needed).
    fn disk(n: usize) -> System {
        let spread = |i: usize, step: f64| (i as f64 * step).fract();
        let position: Vec<[f64; 3]> = (0..n)
            .map(|i| {
                let r = 1.0 + 4.0 * spread(i, 0.618_034);
                let phi = std::f64::consts::TAU * spread(i, 0.754_878);
                [r * phi.cos(), r * phi.sin(), 0.05 * r * (2.0 * spread(i, 0.569_840) - 1.0)]
            })
            .collect();
        let velocity = position
            .iter()
            .map(|x| {
                let r = x[0].hypot(x[1]);
                let v = r.powf(-0.5);
                [-v * x[1] / r, v * x[0] / r, 0.0]
            })
            .collect();
        let gas = Motion::new(
            (0..n as i64).collect(),
            vec![1e-3 / n as f64; n],
            vec![0.1; n],
            position,
            velocity,
        );
        let star = Motion::new(vec![-1], vec![1.0], vec![0.4], vec![[0.0; 3]], vec![[0.0; 3]]);
        let physics = Physics {
            self_gravity: true,
            two_d: false,
            eos: Eos::IsothermalFixed,
            cooling: Cooling::None,
            cooling_floor: None,
            kelvin_per_c2: 1.0,
            sph: standard_sph(),
        };
        System::new(gas, vec![1e-3; n], star, true, physics, standard_numerics(), 0.0).unwrap()
    }

    #[test]
    fn drifted_neighbour_lists_are_those_of_a_search_over_all_pairs() {
        let mut system = disk(2000);
        system.advance().unwrap();
        // Between rebuilds: every third particle active, the tree drifted.
        let t = system.time + system.numerics.base_step / 512.0;
        let active: Vec<u32> = (0..system.gas.len() as u32).step_by(3).collect();
        assert_lists_of_all_pairs(&mut system, t, &active);
        // Some particles outgrow their search radius (their previous h made
        // too small): a few, whose groups and those they reach are gathered
        // anew, then more than are told apart (every group gathered anew).
        for every in [40, 5] {
            for &s in active.iter().step_by(every) {
                system.gas_fields.h[s as usize] *= 0.5;
            }
            assert_lists_of_all_pairs(&mut system, t, &active);
        }
    }

    /// The neighbour phase at `t` for `active` gives the h and the lists of
    /// a search over all pairs.
    fn assert_lists_of_all_pairs(system: &mut System, t: f64, active: &[u32]) {
        let lists = system.neighbour_phase(t, active, false);
        let frame = system.drifted(t);
        let position: Vec<[f64; 3]> = (0..system.gas.len()).map(|s| frame.position(s)).collect();
        let (h, k) = (&system.gas_fields.h, system.physics.sph.n_neighbours);
        for (i, &a) in active.iter().enumerate() {
            let a = a as usize;
            let mut others: Vec<f64> = (0..position.len())
                .filter(|&b| b != a)
                .map(|b| distance2(position[a], position[b]))
                .collect();
            let (_, kth, _) = others.select_nth_unstable_by(k - 1, f64::total_cmp);
            assert_eq!(h[a], 0.5 * kth.sqrt(), "h of slot {a}");
            let expected: Vec<u32> = (0..position.len())
                .filter(|&b| distance2(position[a], position[b]) < (2.0 * h[a].max(h[b])).powi(2))
                .map(|b| b as u32)
                .collect();
            assert_eq!(lists.get(i), expected.as_slice(), "list of slot {a}");
        }
    }
}
