//! State files: the folded initial state of an antenna and checkpoints of any run, in one
//! binary format, so a run resumed from a checkpoint continues bit for bit where it stopped.
//!
//! Layout (little endian): magic `HOOPSIM-STATE` + u32 version, u64 FNV-1a hash of the
//! scenario text, time, counts, then f64 arrays. NaN encodes "none" in optional times.
//!
//! Sections after the net: the truss (tag 0/1), then (version 4) the integrator's scheme
//! state (tag 0/1: the implicit integrator's acceleration, factor point and counters,
//! [`SchemeSnapshot`]). Version 3 files (no scheme section) still load, with no scheme
//! state: exact for the explicit integrator and for fold results; an implicit resume of a
//! stepped version 3 checkpoint is refused (`solver::checkpoint::check_resume`).
//!
//! Version 5 appends the run totals (tag 0/1, [`crate::state_totals`]): the running peaks,
//! energy scale, deployment figures and last drive output a resumed run needs for a
//! summary and a first record of the whole run. Versions 3 and 4 still load without them
//! (a resumed run then says that its summary covers the resumed part only).

use crate::antenna::schedule::TrussEnergy;
use crate::solver::{SchemeSnapshot, TangentPoint};
use crate::truss::dynamics::TrussState;
use std::io::Read;
use std::path::Path;

const MAGIC: &[u8; 13] = b"HOOPSIM-STATE";
const VERSION: u32 = 5;
/// The oldest version still read (it lacks the scheme section).
const OLDEST_VERSION: u32 = 3;

/// Largest magnitude of any value in a state file (SI units): far beyond any physical
/// state of a net, small enough that squares and products stay finite.
pub const MAX_STATE_VALUE: f64 = 1e100;

/// Host-side antenna state at a macro-step boundary.
#[derive(Clone, Debug, PartialEq)]
pub struct TrussSnapshot {
    /// Truss state.
    pub state: TrussState,
    /// When the motor started.
    pub motor_started: Option<f64>,
    /// Truss energy flows.
    pub energy: TrussEnergy,
    /// Macro steps taken.
    pub macro_steps: u64,
    /// Generalized force of the net's reactions over the last macro step (the anchor
    /// predictor's input, `AntennaRun::last_net_force`); empty before the first step.
    pub last_net_force: Vec<f64>,
    /// Deployment progress of the stall criterion; none for a fresh start (fold result).
    pub progress: Option<crate::truss::drive::Progress>,
}

/// Everything needed to continue a run exactly.
#[derive(Clone, Debug, PartialEq)]
pub struct SimState {
    /// FNV-1a hash of the scenario text the state belongs to.
    pub scenario_hash: u64,
    /// Net substep the state was computed with [s].
    pub dt: f64,
    /// hoopsim version that wrote it (a fold cache from another version is not reused).
    pub version: String,
    /// Simulated time [s].
    pub time: f64,
    /// Net substeps taken.
    pub net_steps: u64,
    /// Net slot values.
    pub q: Vec<[f64; 3]>,
    /// Net slot rates.
    pub v: Vec<[f64; 3]>,
    /// Net work of loads and dissipation [J].
    pub net_accumulators: (f64, f64),
    /// The run's starting energy E0 [J], so a resumed run reports the same balance; NaN
    /// only in a state with no net step taken (a fold result): the run takes its own start
    /// energy.
    pub energy_reference: f64,
    /// The truss side, for antenna scenarios.
    pub truss: Option<TrussSnapshot>,
    /// The net integrator's state beyond (q, v) (implicit integrator); None for the
    /// explicit one and for fold results.
    pub scheme: Option<SchemeSnapshot>,
    /// The run's running totals at this point (version 5); None for fold results and
    /// files of older versions.
    pub totals: Option<crate::state_totals::RunTotals>,
}

/// FNV-1a hash of scenario text.
pub fn scenario_hash(text: &str) -> u64 {
    let mut h: u64 = 0xcbf29ce484222325;
    for b in text.bytes() {
        h ^= b as u64;
        h = h.wrapping_mul(0x100000001b3);
    }
    h
}

fn opt(x: Option<f64>) -> f64 {
    x.unwrap_or(f64::NAN)
}
fn unopt(x: f64) -> Option<f64> {
    if x.is_nan() { None } else { Some(x) }
}

struct Writer(Vec<u8>);
impl Writer {
    fn f(&mut self, x: f64) {
        self.0.extend_from_slice(&x.to_le_bytes());
    }
    fn u(&mut self, x: u64) {
        self.0.extend_from_slice(&x.to_le_bytes());
    }
    fn vecs(&mut self, v: &[[f64; 3]]) {
        self.u(v.len() as u64);
        for x in v.iter().flatten() {
            self.f(*x);
        }
    }
    fn list(&mut self, v: &[f64]) {
        self.u(v.len() as u64);
        for x in v {
            self.f(*x);
        }
    }
}

struct Reader<'a> {
    b: &'a [u8],
    at: usize,
}
impl Reader<'_> {
    fn take(&mut self, n: usize) -> Result<&[u8], String> {
        let s = self
            .b
            .get(self.at..self.at + n)
            .ok_or("state file is truncated")?;
        self.at += n;
        Ok(s)
    }
    fn f(&mut self) -> Result<f64, String> {
        Ok(f64::from_le_bytes(
            self.take(8)?.try_into().expect("8 bytes"),
        ))
    }
    fn u(&mut self) -> Result<u64, String> {
        Ok(u64::from_le_bytes(
            self.take(8)?.try_into().expect("8 bytes"),
        ))
    }
    fn len(&mut self, max: usize) -> Result<usize, String> {
        let n = self.u()? as usize;
        if n > max {
            return Err(format!(
                "state file claims {n} entries, more than the file holds"
            ));
        }
        Ok(n)
    }
    fn vecs(&mut self) -> Result<Vec<[f64; 3]>, String> {
        let n = self.len(self.b.len() / 24)?;
        (0..n)
            .map(|_| Ok([self.f()?, self.f()?, self.f()?]))
            .collect()
    }
    fn list(&mut self) -> Result<Vec<f64>, String> {
        let n = self.len(self.b.len() / 8)?;
        (0..n).map(|_| self.f()).collect()
    }
}

/// The scheme section: tag 0 (none) or 1, then the acceleration, the factor point (tag,
/// q, v, frozen set tag and flags) and the six counters.
fn write_scheme(w: &mut Writer, scheme: Option<&SchemeSnapshot>) {
    let Some(sc) = scheme else {
        w.u(0);
        return;
    };
    // Tag 2: six counters (the split steps added); tag 1 files carry five.
    w.u(2);
    w.vecs(&sc.a);
    match &sc.tangent {
        None => w.u(0),
        Some(tp) => {
            w.u(1);
            w.vecs(&tp.q);
            w.vecs(&tp.v);
            match &tp.frozen {
                None => w.u(0),
                Some(f) => {
                    w.u(1);
                    w.list(
                        &f.iter()
                            .map(|&x| if x { 1.0 } else { 0.0 })
                            .collect::<Vec<_>>(),
                    );
                }
            }
        }
    }
    for c in sc.counters {
        w.u(c);
    }
}

fn read_tag(r: &mut Reader, what: &str) -> Result<bool, String> {
    match r.u()? {
        0 => Ok(false),
        1 => Ok(true),
        k => Err(format!("state file: {what} tag {k}; must be 0 or 1")),
    }
}

fn read_scheme(r: &mut Reader) -> Result<Option<SchemeSnapshot>, String> {
    let n_counters = match r.u()? {
        0 => return Ok(None),
        1 => 5,
        2 => 6,
        k => {
            return Err(format!(
                "state file: scheme section tag {k}; must be 0, 1 or 2"
            ));
        }
    };
    let a = r.vecs()?;
    let tangent = if read_tag(r, "factor point")? {
        let q = r.vecs()?;
        let v = r.vecs()?;
        let frozen = if read_tag(r, "frozen set")? {
            Some(
                r.list()?
                    .iter()
                    .map(|x| match *x {
                        0.0 => Ok(false),
                        1.0 => Ok(true),
                        x => Err(format!("state file: frozen-set flag {x}; must be 0 or 1")),
                    })
                    .collect::<Result<Vec<_>, _>>()?,
            )
        } else {
            None
        };
        Some(TangentPoint { q, v, frozen })
    } else {
        None
    };
    let mut counters = [0u64; 6];
    for c in &mut counters[..n_counters] {
        *c = r.u()?;
    }
    Ok(Some(SchemeSnapshot {
        a,
        tangent,
        counters,
    }))
}

impl SimState {
    /// The state of a running net backend (its time, step count, slots and energy
    /// accounts), stamped with this build's version, plus the truss side if any.
    pub fn of_backend(
        backend: &dyn crate::solver::NetBackend,
        scenario_hash: u64,
        energy_reference: f64,
        truss: Option<TrussSnapshot>,
    ) -> SimState {
        let (q, v) = backend.state();
        SimState {
            scenario_hash,
            dt: backend.dt(),
            version: env!("CARGO_PKG_VERSION").to_string(),
            time: backend.time(),
            net_steps: backend.steps_taken(),
            q,
            v,
            net_accumulators: backend.accumulators(),
            energy_reference,
            truss,
            scheme: backend.scheme_snapshot(),
            totals: None,
        }
    }

    /// A plain-net state at rest, with nothing accumulated: the net's slot values `q` at
    /// `time` after `net_steps` substeps of `dt`, zero rates, energy reference
    /// `energy_reference` (NaN: the run takes its own), no truss, scheme or totals. What a
    /// tool writes to start a run from a state of its own, and the tests' and the fuzzer's
    /// base state.
    pub fn plain_net(
        scenario_hash: u64,
        dt: f64,
        (time, net_steps): (f64, u64),
        q: Vec<[f64; 3]>,
        energy_reference: f64,
    ) -> SimState {
        SimState {
            scenario_hash,
            dt,
            version: env!("CARGO_PKG_VERSION").to_string(),
            time,
            net_steps,
            v: vec![[0.0; 3]; q.len()],
            q,
            net_accumulators: (0.0, 0.0),
            energy_reference,
            truss: None,
            scheme: None,
            totals: None,
        }
    }

    /// Serialises the state.
    pub fn to_bytes(&self) -> Vec<u8> {
        let mut w = Writer(Vec::new());
        w.0.extend_from_slice(MAGIC);
        w.0.extend_from_slice(&VERSION.to_le_bytes());
        w.u(self.scenario_hash);
        w.f(self.dt);
        w.u(self.version.len() as u64);
        w.0.extend_from_slice(self.version.as_bytes());
        w.f(self.time);
        w.u(self.net_steps);
        w.vecs(&self.q);
        w.vecs(&self.v);
        w.f(self.net_accumulators.0);
        w.f(self.net_accumulators.1);
        w.f(self.energy_reference);
        match &self.truss {
            None => w.u(0),
            Some(t) => {
                w.u(1);
                w.list(&t.state.theta);
                w.list(&t.state.theta_dot);
                w.list(
                    &t.state
                        .latched
                        .iter()
                        .map(|l| if *l { 1.0 } else { 0.0 })
                        .collect::<Vec<_>>(),
                );
                w.list(
                    &t.state
                        .lock_time
                        .iter()
                        .map(|x| opt(*x))
                        .collect::<Vec<_>>(),
                );
                w.list(&t.state.base);
                w.list(&t.state.base_vel);
                w.f(opt(t.motor_started));
                w.f(t.energy.work_springs);
                w.f(t.energy.work_cable);
                w.f(t.energy.dissipated);
                w.f(t.energy.stops_numerical);
                w.u(t.macro_steps);
                w.list(&t.last_net_force);
                match t.progress {
                    Some(p) => w.list(&[p.max_mean_angle, p.time]),
                    None => w.list(&[]),
                }
            }
        }
        write_scheme(&mut w, self.scheme.as_ref());
        crate::state_totals::write(&mut w.0, self.totals.as_ref());
        w.0
    }

    /// Parses a state.
    pub fn from_bytes(b: &[u8]) -> Result<SimState, String> {
        if b.len() < 17 || &b[..13] != MAGIC {
            return Err("not a hoopsim state file (bad magic)".into());
        }
        let version = u32::from_le_bytes(b[13..17].try_into().expect("4 bytes"));
        if !(OLDEST_VERSION..=VERSION).contains(&version) {
            return Err(format!(
                "state file version {version}; this hoopsim reads versions {OLDEST_VERSION} to {VERSION}"
            ));
        }
        let file_version = version;
        let mut r = Reader { b, at: 17 };
        let scenario_hash = r.u()?;
        let dt = r.f()?;
        let vlen = r.len(64)?;
        let version = String::from_utf8(r.take(vlen)?.to_vec())
            .map_err(|_| "state file: version is not UTF-8")?;
        let time = r.f()?;
        let net_steps = r.u()?;
        let q = r.vecs()?;
        let v = r.vecs()?;
        let net_accumulators = (r.f()?, r.f()?);
        let energy_reference = r.f()?;
        let truss = match r.u()? {
            0 => None,
            1 => {
                let theta = r.list()?;
                let theta_dot = r.list()?;
                let latched = r
                    .list()?
                    .iter()
                    .map(|x| match *x {
                        0.0 => Ok(false),
                        1.0 => Ok(true),
                        x => Err(format!("state file: latched flag {x}; must be 0 or 1")),
                    })
                    .collect::<Result<Vec<_>, _>>()?;
                let lock_time = r.list()?.into_iter().map(unopt).collect();
                let base = r.list()?;
                let base_vel = r.list()?;
                let three = |v: Vec<f64>| -> Result<[f64; 3], String> {
                    v.try_into().map_err(|_| "bad root vector".to_string())
                };
                let state = TrussState {
                    theta,
                    theta_dot,
                    latched,
                    lock_time,
                    base: three(base)?,
                    base_vel: three(base_vel)?,
                };
                let motor_started = unopt(r.f()?);
                let energy = TrussEnergy {
                    work_springs: r.f()?,
                    work_cable: r.f()?,
                    dissipated: r.f()?,
                    stops_numerical: r.f()?,
                };
                let macro_steps = r.u()?;
                let last_net_force = r.list()?;
                let progress = match r.list()?.as_slice() {
                    [] => None,
                    [a, t] => Some(crate::truss::drive::Progress {
                        max_mean_angle: *a,
                        time: *t,
                    }),
                    _ => return Err("state file: bad progress record".into()),
                };
                Some(TrussSnapshot {
                    state,
                    motor_started,
                    energy,
                    macro_steps,
                    last_net_force,
                    progress,
                })
            }
            k => return Err(format!("state file: unknown section tag {k}")),
        };
        let scheme = if file_version >= 4 {
            read_scheme(&mut r)?
        } else {
            None
        };
        let totals = if file_version >= 5 {
            let mut c = crate::state_totals::Cursor { b, at: r.at };
            let t = crate::state_totals::read(&mut c)?;
            r.at = c.at;
            t
        } else {
            None
        };
        if r.at != b.len() {
            return Err(format!(
                "state file has {} trailing bytes after the end of the state",
                b.len() - r.at
            ));
        }
        let st = SimState {
            scenario_hash,
            dt,
            version,
            time,
            net_steps,
            q,
            v,
            net_accumulators,
            energy_reference,
            truss,
            scheme,
            totals,
        };
        st.check_values()?;
        Ok(st)
    }

    /// Every value must be one a run can continue from: finite, and within
    /// [`MAX_STATE_VALUE`] in magnitude (a position of 1e300 m is no state to resume);
    /// times and the step >= 0; optional times (lock, motor start) NaN or finite.
    pub fn check_values(&self) -> Result<(), String> {
        let bad = |what: &str, x: f64| -> Result<(), String> {
            if x.is_finite() && x.abs() <= MAX_STATE_VALUE {
                Ok(())
            } else {
                Err(format!(
                    "{what} is {}; a state value must be finite and within +-{MAX_STATE_VALUE:e}",
                    crate::net::admit::num(x)
                ))
            }
        };
        bad("dt", self.dt)?;
        if self.dt <= 0.0 {
            return Err(format!("dt is {}; must be > 0", self.dt));
        }
        bad("time", self.time)?;
        if self.time < 0.0 {
            return Err(format!("time is {}; must be >= 0", self.time));
        }
        for (name, list) in [("q", &self.q), ("v", &self.v)] {
            for (i, x) in list.iter().enumerate() {
                for c in 0..3 {
                    bad(&format!("{name}[{i}][{c}]"), x[c])?;
                }
            }
        }
        bad("the work of loads", self.net_accumulators.0)?;
        bad("the dissipated energy", self.net_accumulators.1)?;
        // NaN marks a state from which no run has started yet (a fold result: no net
        // step taken): the run then takes its own start energy as the reference. A state
        // that has stepped must carry a value.
        if !(self.energy_reference.is_nan() && self.net_steps == 0) {
            bad("the energy reference", self.energy_reference)?;
        }
        if let Some(t) = &self.truss {
            let s = &t.state;
            for (name, list) in [
                ("theta", &s.theta),
                ("theta_dot", &s.theta_dot),
                ("base", &s.base.to_vec()),
                ("base_vel", &s.base_vel.to_vec()),
            ] {
                for (i, x) in list.iter().enumerate() {
                    bad(&format!("{name}[{i}]"), *x)?;
                }
            }
            let n = s.theta.len();
            if s.theta_dot.len() != n || s.latched.len() != n || s.lock_time.len() != n {
                return Err(format!(
                    "truss lists differ in length (theta {n}, theta_dot {}, latched {}, lock times {})",
                    s.theta_dot.len(),
                    s.latched.len(),
                    s.lock_time.len()
                ));
            }
            for (i, x) in s.lock_time.iter().enumerate() {
                if let Some(x) = x {
                    bad(&format!("lock_time[{i}]"), *x)?;
                }
            }
            if let Some(x) = t.motor_started {
                bad("motor start time", x)?;
            }
            bad("the spring work", t.energy.work_springs)?;
            bad("the cable work", t.energy.work_cable)?;
            bad("the truss dissipation", t.energy.dissipated)?;
        }
        if let Some(sc) = &self.scheme {
            let n = self.q.len();
            let mut lists = vec![("scheme acceleration", &sc.a)];
            if let Some(tp) = &sc.tangent {
                lists.push(("factor point q", &tp.q));
                lists.push(("factor point v", &tp.v));
            }
            for (name, list) in lists {
                if list.len() != n {
                    return Err(format!("{name} has {} slots, the state {n}", list.len()));
                }
                for (i, x) in list.iter().enumerate() {
                    for c in 0..3 {
                        bad(&format!("{name}[{i}][{c}]"), x[c])?;
                    }
                }
            }
        }
        Ok(())
    }

    /// Writes the state atomically (a unique temporary file, then rename).
    /// Refuses to replace anything but a regular file (see [`crate::safe_write`]).
    pub fn write(&self, path: &Path) -> std::io::Result<()> {
        crate::safe_write::write_atomic(path, &self.to_bytes())
    }

    /// Reads a state file.
    pub fn read(path: &Path) -> Result<SimState, String> {
        let mut b = Vec::new();
        std::fs::File::open(path)
            .and_then(|mut f| f.read_to_end(&mut b))
            .map_err(|e| format!("cannot read {}: {e}", path.display()))?;
        SimState::from_bytes(&b)
    }
}
