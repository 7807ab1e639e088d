//! A model of a run's throughput beyond the machine at hand: an analytic bound on CPU time,
//! calibrated by costs `launcher bench --scaling` measures on this machine, and checked against
//! every point that sweep measures.
//!
//! Why analytic rather than a discrete-event simulation: the system's parts are loops that each
//! run flat out unless a shared resource stops them (a core, the learner's update, the rate
//! limiter), so the steady state is the least of a few rates, and each rate is a measured cost.
//! Queues matter only for latency (the policy lag), which the model takes from the measured
//! weight broadcast.
//!
//! Per host of `C` cores, with `N` actor processes (one thread each) and, on the learner host,
//! the learner's `L` threads:
//!
//! - an actor makes one scene step in `step_s` seconds of a core (simulation and inference);
//! - the learner makes one update in `update_s(L)` seconds of wall time on `L` free cores,
//!   for a full batch (every robot of every replayed scene an ego sample, as the in-process
//!   bench measures it); a training batch holds only the robots still driving, a share `e` of
//!   the slots (a property of the policy and the episode mix, measured in a run), and costs
//!   `e · update_s(L)`: the update's work is linear in its ego samples;
//! - a transition crossing hosts costs `link_s` seconds of a core on each side (the gateways).
//!
//! **Rate limiter off.** Every actor wants a whole core and the learner `cores(L)` of them (what
//! its update loop keeps busy, measured: its passes do not all run in parallel); when the
//! demand `D = N + cores(L)` exceeds `C`, the kernel gives each `C / D` of what it wants (a fair
//! share). Scene steps/s `S = N · share / step_s`, updates/s `U = share / update_s(L)`.
//!
//! **Rate limiter on** (`ratio` updates per scene step). `U = ratio · S` and `S` is the least of
//! what the actors can make (`N / step_s`), what the learner allows (`1 / (ratio · update_s)`)
//! and what the cores hold (`C / (step_s + ratio · L · update_s)` on one host).
//!
//! The learner's utilisation is `U · update_s(L)`: the share of wall time it spends updating.
//!
//! **Hosts on one machine** (network namespaces, `bench --scaling --hosts`): the hosts share
//! the machine's `C` cores, so it is one host whose remote share of the steps also pays the
//! link on both sides (both gateways run on these cores).

/// Costs measured on this machine.
#[derive(Clone, Debug, PartialEq)]
pub struct Costs {
    /// Core-seconds of one scene step of an actor (simulation and inference), by robots per
    /// scene: `(robots, seconds)`, interpolated linearly between the measured counts.
    pub step_s: Vec<(usize, f64)>,
    /// Wall seconds of one TD3 update on `threads` free cores: `(threads, seconds)`.
    pub update_s: Vec<(usize, f64)>,
    /// Cores the learner's update loop keeps busy with `threads` threads (its passes do not
    /// all run in parallel): `(threads, cores)`.
    pub learner_cores: Vec<(usize, f64)>,
    /// The update's cost at a number of robots a scene (the batch holds 60 scenes) over its
    /// cost at the first count: `(robots, factor)`.
    pub update_robots: Vec<(usize, f64)>,
    /// Core-seconds of one transition through a host link (Zenoh), on each side.
    pub link_s: f64,
}

impl Costs {
    /// A scene step with `robots` robots.
    pub fn step(&self, robots: usize) -> f64 {
        interpolate(&self.step_s, robots)
    }

    /// An update with `threads` learner threads, of scenes of `robots` robots.
    pub fn update(&self, threads: usize, robots: usize) -> f64 {
        interpolate(&self.update_s, threads) * interpolate(&self.update_robots, robots)
    }

    /// Cores a learner of `threads` threads keeps busy while it updates.
    pub fn learner_cores(&self, threads: usize) -> f64 {
        interpolate(&self.learner_cores, threads)
    }
}

/// `(x, y)` points sorted by x: y at `x`, linear between them, the nearest end's beyond.
fn interpolate(points: &[(usize, f64)], x: usize) -> f64 {
    let Some(&(x0, y0)) = points.first() else { return f64::NAN };
    if x <= x0 {
        return y0;
    }
    for w in points.windows(2) {
        let ((a, ya), (b, yb)) = (w[0], w[1]);
        if x <= b {
            return ya + (yb - ya) * (x - a) as f64 / (b - a) as f64;
        }
    }
    points.last().map_or(f64::NAN, |p| p.1)
}

/// One configuration of a run.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Setup {
    /// Actor processes in all.
    pub actors: usize,
    /// Hosts (the first holds the learner); actors are spread evenly, the learner host's
    /// share rounded up.
    pub hosts: usize,
    /// Cores per host.
    pub cores: usize,
    /// Robots per scene.
    pub robots: usize,
    /// Learner threads.
    pub learner_threads: usize,
    /// `Some(ratio)`: the rate limiter on at `rate.updates_per_step = ratio`; `None`: off.
    pub rate: Option<f64>,
    /// The learner only receives (no updates): the actors' and the transport's own scaling.
    pub ingest_only: bool,
    /// The share of robot slots in an update batch that are ego samples (robots still
    /// driving), in (0, 1]: 1 prices full batches.
    pub ego_share: f64,
    /// The hosts are network namespaces of one machine of `cores` cores, not machines.
    pub same_machine: bool,
}

/// What the model predicts for a [`Setup`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Prediction {
    /// Scene steps per second into the replay, all hosts.
    pub steps_per_s: f64,
    /// TD3 updates per second.
    pub updates_per_s: f64,
    /// Share of wall time the learner spends updating, in [0, 1].
    pub learner_utilisation: f64,
    /// What limits the run: `actors`, `learner`, `cores` or `fair share` (rate limiter off).
    pub limit: &'static str,
}

/// The model's prediction for `s` with costs `c`.
pub fn predict(c: &Costs, s: &Setup) -> Prediction {
    let step = c.step(s.robots);
    let hosts = s.hosts.max(1);
    // Actors on the learner host (rounded up) and on each other host.
    let local = s.actors.div_ceil(hosts);
    let remote_each = if hosts > 1 { (s.actors - local) as f64 / (hosts - 1) as f64 } else { 0.0 };
    let cores = s.cores as f64;
    let l = if s.ingest_only { 0 } else { s.learner_threads };
    let update = c.update(s.learner_threads.max(1), s.robots) * s.ego_share;
    // A remote host: its actors alone, and its gateway's share of each transition.
    let remote_rate = |n: f64| if n <= 0.0 { 0.0 } else { n.min(cores) / step * (step / (step + c.link_s)) };
    if s.same_machine && hosts > 1 {
        return one_machine(c, s, step, update);
    }
    match (s.rate, s.ingest_only) {
        (_, true) | (None, _) => {
            // Every actor wants a core, the learner what its loop keeps busy: a fair share on
            // the learner host.
            let threads = local as f64 + if l == 0 { 0.0 } else { c.learner_cores(l) };
            let share = if threads > cores { cores / threads } else { 1.0 };
            let steps = local as f64 * share / step + (hosts - 1) as f64 * remote_rate(remote_each);
            let updates = if l == 0 { 0.0 } else { share / update };
            let limit = if threads > cores { "fair share" } else { "actors" };
            Prediction { steps_per_s: steps, updates_per_s: updates, learner_utilisation: (updates * update).min(1.0), limit }
        }
        (Some(ratio), false) => {
            let actors_cap = local as f64 / step + (hosts - 1) as f64 * remote_rate(remote_each);
            let learner_cap = 1.0 / (ratio * update);
            // The learner host's cores: its actors' steps, the updates they pay for (all
            // hosts' steps), and the gateway's share of the remote steps.
            let remote_share = if s.actors == 0 { 0.0 } else { 1.0 - local as f64 / s.actors as f64 };
            let per_step_on_learner_host = (1.0 - remote_share) * step + ratio * c.learner_cores(l.max(1)) * update + remote_share * c.link_s;
            let cores_cap = cores / per_step_on_learner_host;
            let (steps, limit) = [(actors_cap, "actors"), (learner_cap, "learner"), (cores_cap, "cores")]
                .into_iter()
                .fold((f64::INFINITY, "actors"), |best, x| if x.0 < best.0 { x } else { best });
            let updates = ratio * steps;
            Prediction { steps_per_s: steps, updates_per_s: updates, learner_utilisation: (updates * update).min(1.0), limit }
        }
    }
}

/// Hosts that are namespaces of one machine: its cores hold every actor, the learner and both
/// gateways' share of the remote steps.
fn one_machine(c: &Costs, s: &Setup, step: f64, update: f64) -> Prediction {
    let local = s.actors.div_ceil(s.hosts);
    let remote_share = 1.0 - local as f64 / s.actors.max(1) as f64;
    let per_step = step + remote_share * 2.0 * c.link_s;
    let cores = s.cores as f64;
    let actors_cap = s.actors as f64 / step;
    let (steps, updates, limit) = match s.rate {
        Some(ratio) => {
            let learner_cap = 1.0 / (ratio * update);
            let cores_cap = cores / (per_step + ratio * c.learner_cores(s.learner_threads.max(1)) * update);
            let (steps, limit) = [(actors_cap, "actors"), (learner_cap, "learner"), (cores_cap, "cores")].into_iter().fold((f64::INFINITY, "actors"), |b, x| if x.0 < b.0 { x } else { b });
            (steps, ratio * steps, limit)
        }
        // Rate limiter off: everyone's fair share of the cores, the learner's beside the actors'.
        None => {
            let threads = s.actors as f64 + c.learner_cores(s.learner_threads);
            let share = if threads > cores { cores / threads } else { 1.0 };
            (s.actors as f64 * share / per_step, share / update, if threads > cores { "fair share" } else { "actors" })
        }
    };
    Prediction { steps_per_s: steps, updates_per_s: updates, learner_utilisation: (updates * update).min(1.0), limit }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// 1 ms a scene step of 3 robots, 2 ms of 8; an update 10 ms on 1 thread (1 core busy), 6
    /// ms on 2 (1.5 cores busy).
    fn costs() -> Costs {
        Costs { step_s: vec![(3, 1e-3), (8, 2e-3)], update_s: vec![(1, 10e-3), (2, 6e-3)], learner_cores: vec![(1, 1.0), (2, 1.5)], update_robots: vec![(3, 1.0), (8, 2.0)], link_s: 1e-5 }
    }

    fn setup(actors: usize, rate: Option<f64>) -> Setup {
        Setup { actors, hosts: 1, cores: 2, robots: 3, learner_threads: 1, rate, ingest_only: false, ego_share: 1.0, same_machine: false }
    }

    #[test]
    fn costs_interpolate_between_and_hold_beyond_the_measured_points() {
        let c = costs();
        assert_eq!((c.step(3), c.step(8), c.step(1), c.step(12)), (1e-3, 2e-3, 1e-3, 2e-3));
        assert!((c.step(5) - 1.4e-3).abs() < 1e-12, "two fifths of the way from 3 to 8");
        assert_eq!((c.update(2, 3), c.learner_cores(2)), (6e-3, 1.5));
        assert!((c.update(1, 8) - 20e-3).abs() < 1e-12, "twice the cost at 8 robots");
    }

    #[test]
    fn rate_limiter_off_shares_the_cores_fairly() {
        // 1 actor + 1 learner thread on 2 cores: each a whole core.
        let p = predict(&costs(), &setup(1, None));
        assert!((p.steps_per_s - 1000.0).abs() < 1e-9 && (p.updates_per_s - 100.0).abs() < 1e-9, "{p:?}");
        assert_eq!((p.learner_utilisation, p.limit), (1.0, "actors"));
        // 3 actors + 1 learner thread on 2 cores: half a core each (by hand: 3 · 0.5 / 1 ms;
        // 0.5 / 10 ms).
        let p = predict(&costs(), &setup(3, None));
        assert!((p.steps_per_s - 1500.0).abs() < 1e-9 && (p.updates_per_s - 50.0).abs() < 1e-9, "{p:?}");
        assert_eq!(p.limit, "fair share");
    }

    #[test]
    fn rate_limiter_on_takes_the_least_of_actors_learner_and_cores() {
        // Ratio 1: the learner allows 100 steps/s, the actors 2000, the cores 2 / (1 ms + 10
        // ms) = 181.8: the learner limits, 100 updates/s at full utilisation.
        let p = predict(&costs(), &setup(2, Some(1.0)));
        assert!((p.steps_per_s - 100.0).abs() < 1e-9 && (p.updates_per_s - 100.0).abs() < 1e-9);
        assert_eq!((p.limit, p.learner_utilisation), ("learner", 1.0));
        // Ratio 0.01: the learner allows 10,000, the cores 2 / (1 ms + 0.1 ms) = 1818.2, the
        // actors 2 / 1 ms = 2000: the cores limit.
        let p = predict(&costs(), &setup(2, Some(0.01)));
        assert!((p.steps_per_s - 2.0 / 1.1e-3).abs() < 1e-6, "{p:?}");
        assert_eq!(p.limit, "cores");
        // One actor: it limits, at 1000 steps/s and 10 updates/s, 10 % of the learner's time.
        let p = predict(&costs(), &setup(1, Some(0.01)));
        assert!((p.steps_per_s - 1000.0).abs() < 1e-9 && (p.learner_utilisation - 0.1).abs() < 1e-9);
        assert_eq!(p.limit, "actors");
    }

    #[test]
    fn half_full_batches_cost_half_an_update() {
        // Ratio 1, half the slots ego samples: an update costs 5 ms, so the learner allows 200
        // steps/s; the cores 2 / (1 ms + 5 ms) = 333.3; the actors 2000: the learner limits.
        let s = Setup { ego_share: 0.5, ..setup(2, Some(1.0)) };
        let p = predict(&costs(), &s);
        assert!((p.steps_per_s - 200.0).abs() < 1e-9 && (p.updates_per_s - 200.0).abs() < 1e-9, "{p:?}");
        assert_eq!((p.limit, p.learner_utilisation), ("learner", 1.0));
        // Rate limiter off, 1 actor: a whole core each, 1 / 5 ms = 200 updates/s.
        let p = predict(&costs(), &Setup { ego_share: 0.5, ..setup(1, None) });
        assert!((p.updates_per_s - 200.0).abs() < 1e-9, "{p:?}");
    }

    #[test]
    fn a_second_host_adds_its_actors_and_costs_the_link() {
        // 4 actors on 2 hosts of 2 cores, ratio 0.01: 2 local (2000/s) + 2 remote (2000/s
        // less the link's share 1e-5 / 1.01e-3) = 3980.2; the learner host's cores per step:
        // half a step, 1 % of an update and half a link crossing.
        let s = Setup { hosts: 2, ..setup(4, Some(0.01)) };
        let p = predict(&costs(), &s);
        let actors: f64 = 2000.0 + 2000.0 * (1e-3 / 1.01e-3);
        let cores = 2.0 / (0.5e-3 + 0.01 * 10e-3 + 0.5e-5);
        assert!((p.steps_per_s - actors.min(cores)).abs() < 1e-6, "{p:?} vs {actors} {cores}");
        assert!(p.steps_per_s > predict(&costs(), &setup(2, Some(0.01))).steps_per_s * 1.3, "two hosts pay off here");
    }

    #[test]
    fn two_namespaces_of_one_machine_share_its_cores_and_pay_the_link_twice() {
        // 2 actors, one per namespace, ratio 0.01 on 2 cores: half the steps cross, each
        // crossing costs both gateways 1e-5 s; cores: 2 / (1 ms + 0.5 · 2e-5 + 0.01 · 10 ms) =
        // 1801.8 steps/s, below the actors' 2000 and the learner's 10,000.
        let s = Setup { hosts: 2, same_machine: true, ..setup(2, Some(0.01)) };
        let p = predict(&costs(), &s);
        assert!((p.steps_per_s - 2.0 / (1e-3 + 1e-5 + 1e-4)).abs() < 1e-6, "{p:?}");
        assert_eq!(p.limit, "cores");
        // One actor on one host is the actors' limit, 1000 steps/s: the second namespace gives 1.8x.
        assert!((predict(&costs(), &setup(1, Some(0.01))).steps_per_s - 1000.0).abs() < 1e-9);
    }
}
