//! The run-totals section of a state file: what a resumed run needs, besides the state
//! it continues from, so that its summary and its first record are those of the whole run
//! and not of the resumed part only.
//!
//! - The run loop's running extremes: the largest element tension of every group and the
//!   largest energy scale seen (the relative energy residual is divided by it).
//! - For an antenna, the deployment tracker's figures (motor peak force, theta spread at
//!   the first lock, peak lock torque, the recent angle history of the jam criterion).
//! - For an antenna, the drive output of the last macro step as recorded (spring torques,
//!   equivalent forces, cable tensions, pulley attenuations, motor force): the drive is
//!   evaluated at the start of each macro step, so the record at the resume time shows
//!   the drive of the step that ended there, which only the state file can know.
//!
//! Layout (little endian, appended after the other sections): u64 tag 0 (none: a fold
//! result or a file of an older version) or 1, then the group peaks (u64 count + f64; -inf
//! for a group not seen yet), the energy scale (f64), u64 tag 0/1 for the antenna part:
//! motor peak force, spread at first lock (NaN: none yet), peak lock torque (3 f64), the
//! history (u64 count, each a time f64 and a list of angles), the best angles before the
//! history (list), then the drive: spring torques, equivalent forces, cable tensions,
//! attenuations (4 lists) and the motor force (f64), and the stowability report of the
//! fold the run started from as JSON text (u64 length + UTF-8; 0: none).

use crate::outcome::deployment::DeploymentTracker;
use crate::truss::drive::DriveOutput;

/// The running totals of a run at a checkpoint.
#[derive(Clone, Debug, PartialEq)]
pub struct RunTotals {
    /// Largest element tension per group so far [N] (-inf: none seen).
    pub peaks: Vec<f64>,
    /// Largest energy scale max(|E|, |W|, |D|) so far [J].
    pub energy_scale: f64,
    /// The antenna's part; None for a plain net.
    pub deployment: Option<DeploymentTotals>,
}

/// The antenna's running figures at a checkpoint.
#[derive(Clone, Debug, PartialEq)]
pub struct DeploymentTotals {
    /// Largest motor force [N].
    pub motor_peak_force: f64,
    /// Theta spread at the first lock [rad].
    pub spread_at_first_lock: Option<f64>,
    /// Largest lock-stop torque [N m].
    pub peak_lock_torque: f64,
    /// (time, theta) of the recent macro steps (the jam window).
    pub history: Vec<(f64, Vec<f64>)>,
    /// Largest angle of each cell before the history [rad].
    pub best_before: Vec<f64>,
    /// The drive output of the last macro step, as recorded.
    pub drive: RecordedDrive,
    /// The stowability report of the fold the run started from (a checkpoint's net is no
    /// longer the stowed one, so only the state file can carry it).
    pub stowage: Option<crate::outcome::stowage::Stowage>,
}

/// The recorded part of a [`DriveOutput`].
#[derive(Clone, Debug, Default, PartialEq)]
pub struct RecordedDrive {
    /// Torque of one spring per cell [N m].
    pub spring_torque: Vec<f64>,
    /// Equivalent diagonal force per cell [N].
    pub equivalent_force: Vec<f64>,
    /// Cable tension per diagonal [N].
    pub cable_tension: Vec<f64>,
    /// Attenuation per pulley [-].
    pub attenuation: Vec<f64>,
    /// Motor force [N].
    pub motor_force: f64,
}

impl DeploymentTotals {
    /// The figures of a tracker and the drive output of the last macro step.
    pub fn of(
        tracker: &DeploymentTracker,
        drive: &DriveOutput,
        stowage: Option<crate::outcome::stowage::Stowage>,
    ) -> DeploymentTotals {
        DeploymentTotals {
            motor_peak_force: tracker.motor_peak_force,
            spread_at_first_lock: tracker.spread_at_first_lock,
            peak_lock_torque: tracker.peak_lock_torque,
            history: tracker.history.iter().cloned().collect(),
            best_before: tracker.best_before.clone(),
            drive: RecordedDrive {
                spring_torque: drive.spring_torque.clone(),
                equivalent_force: drive.equivalent_force.clone(),
                cable_tension: drive.cable_tension.clone(),
                attenuation: drive.attenuation.clone(),
                motor_force: drive.motor_force,
            },
            stowage,
        }
    }

    /// The tracker these figures were taken from.
    pub fn tracker(&self) -> DeploymentTracker {
        DeploymentTracker {
            motor_peak_force: self.motor_peak_force,
            spread_at_first_lock: self.spread_at_first_lock,
            peak_lock_torque: self.peak_lock_torque,
            history: self.history.iter().cloned().collect(),
            best_before: self.best_before.clone(),
        }
    }

    /// The drive output to record first (the rest of it is recomputed by the next step).
    pub fn drive_output(&self) -> DriveOutput {
        let d = &self.drive;
        DriveOutput {
            spring_torque: d.spring_torque.clone(),
            equivalent_force: d.equivalent_force.clone(),
            cable_tension: d.cable_tension.clone(),
            attenuation: d.attenuation.clone(),
            motor_force: d.motor_force,
            ..DriveOutput::default()
        }
    }
}

fn f(b: &mut Vec<u8>, x: f64) {
    b.extend_from_slice(&x.to_le_bytes());
}
fn u(b: &mut Vec<u8>, x: u64) {
    b.extend_from_slice(&x.to_le_bytes());
}
fn list(b: &mut Vec<u8>, v: &[f64]) {
    u(b, v.len() as u64);
    v.iter().for_each(|x| f(b, *x));
}

/// Appends the section for `totals` (tag 0 when None).
pub fn write(b: &mut Vec<u8>, totals: Option<&RunTotals>) {
    let Some(t) = totals else {
        u(b, 0);
        return;
    };
    u(b, 1);
    list(b, &t.peaks);
    f(b, t.energy_scale);
    let Some(d) = &t.deployment else {
        u(b, 0);
        return;
    };
    u(b, 1);
    f(b, d.motor_peak_force);
    f(b, d.spread_at_first_lock.unwrap_or(f64::NAN));
    f(b, d.peak_lock_torque);
    u(b, d.history.len() as u64);
    for (time, theta) in &d.history {
        f(b, *time);
        list(b, theta);
    }
    list(b, &d.best_before);
    let r = &d.drive;
    for v in [
        &r.spring_torque,
        &r.equivalent_force,
        &r.cable_tension,
        &r.attenuation,
    ] {
        list(b, v);
    }
    f(b, r.motor_force);
    let json = d
        .stowage
        .as_ref()
        .and_then(|s| serde_json::to_string(s).ok())
        .unwrap_or_default();
    u(b, json.len() as u64);
    b.extend_from_slice(json.as_bytes());
}

/// A cursor over the bytes of a state file (the section reads from `at` on).
pub struct Cursor<'a> {
    /// The whole file.
    pub b: &'a [u8],
    /// Where the next value starts.
    pub at: usize,
}

impl Cursor<'_> {
    fn take8(&mut self) -> Result<[u8; 8], String> {
        let s = self
            .b
            .get(self.at..self.at + 8)
            .ok_or("state file is truncated (run totals)")?;
        self.at += 8;
        let mut a = [0u8; 8];
        a.copy_from_slice(s);
        Ok(a)
    }
    fn f(&mut self) -> Result<f64, String> {
        Ok(f64::from_le_bytes(self.take8()?))
    }
    fn u(&mut self) -> Result<u64, String> {
        Ok(u64::from_le_bytes(self.take8()?))
    }
    fn count(&mut self, width: usize) -> Result<usize, String> {
        let n = self.u()?;
        if n > (self.b.len() / width) as u64 {
            return Err(format!(
                "state file claims {n} run-total entries, more than the file holds"
            ));
        }
        Ok(n as usize)
    }
    fn list(&mut self) -> Result<Vec<f64>, String> {
        let n = self.count(8)?;
        (0..n).map(|_| self.f()).collect()
    }
}

/// Reads the section (see the module docs).
pub fn read(r: &mut Cursor<'_>) -> Result<Option<RunTotals>, String> {
    match r.u()? {
        0 => return Ok(None),
        1 => {}
        k => return Err(format!("state file: unknown run-totals tag {k}")),
    }
    let peaks = r.list()?;
    let energy_scale = r.f()?;
    let deployment = match r.u()? {
        0 => None,
        1 => {
            let motor_peak_force = r.f()?;
            let spread = r.f()?;
            let peak_lock_torque = r.f()?;
            let n = r.count(16)?;
            let history = (0..n)
                .map(|_| Ok((r.f()?, r.list()?)))
                .collect::<Result<Vec<_>, String>>()?;
            let best_before = r.list()?;
            let drive = RecordedDrive {
                spring_torque: r.list()?,
                equivalent_force: r.list()?,
                cable_tension: r.list()?,
                attenuation: r.list()?,
                motor_force: r.f()?,
            };
            let n = r.count(1)?;
            let text =
                r.b.get(r.at..r.at + n)
                    .ok_or("state file is truncated (stowage)")?;
            r.at += n;
            let stowage = if n == 0 {
                None
            } else {
                Some(
                    serde_json::from_slice(text)
                        .map_err(|e| format!("state file: bad stowage report ({e})"))?,
                )
            };
            Some(DeploymentTotals {
                motor_peak_force,
                spread_at_first_lock: (!spread.is_nan()).then_some(spread),
                peak_lock_torque,
                history,
                best_before,
                drive,
                stowage,
            })
        }
        k => return Err(format!("state file: unknown deployment-totals tag {k}")),
    };
    let t = RunTotals {
        peaks,
        energy_scale,
        deployment,
    };
    check(&t)?;
    Ok(Some(t))
}

/// Every value finite and within [`crate::state::MAX_STATE_VALUE`] (a group peak and a best
/// angle may also be -inf: nothing seen yet), the energy scale >= 0.
pub fn check(t: &RunTotals) -> Result<(), String> {
    let max = crate::state::MAX_STATE_VALUE;
    let ok = |x: f64| x.is_finite() && x.abs() <= max;
    let bad = |what: String, x: f64| {
        Err(format!(
            "{what} is {}; a state value must be finite and within +-{max:e}",
            crate::net::admit::num(x)
        ))
    };
    for (i, p) in t.peaks.iter().enumerate() {
        if !(ok(*p) || *p == f64::NEG_INFINITY) {
            return bad(format!("the peak tension of group {i}"), *p);
        }
    }
    if !(ok(t.energy_scale) && t.energy_scale >= 0.0) {
        return bad("the energy scale".into(), t.energy_scale);
    }
    let Some(d) = &t.deployment else {
        return Ok(());
    };
    let scalars = [
        ("the motor peak force", d.motor_peak_force),
        ("the peak lock torque", d.peak_lock_torque),
        ("the drive's motor force", d.drive.motor_force),
    ];
    for (what, x) in scalars.into_iter().chain(
        d.spread_at_first_lock
            .map(|s| ("the spread at the first lock", s)),
    ) {
        if !ok(x) {
            return bad(what.into(), x);
        }
    }
    for (i, (time, theta)) in d.history.iter().enumerate() {
        if let Some(x) = std::iter::once(time).chain(theta).find(|x| !ok(**x)) {
            return bad(format!("history entry {i}"), *x);
        }
    }
    if let Some(x) = d
        .best_before
        .iter()
        .find(|x| !(ok(**x) || **x == f64::NEG_INFINITY))
    {
        return bad("a best angle before the history".into(), *x);
    }
    let r = &d.drive;
    for (what, v) in [
        ("the spring torques", &r.spring_torque),
        ("the equivalent forces", &r.equivalent_force),
        ("the cable tensions", &r.cable_tension),
        ("the attenuations", &r.attenuation),
    ] {
        if let Some(x) = v.iter().find(|x| !ok(**x)) {
            return bad(format!("one of {what}"), *x);
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sample() -> RunTotals {
        RunTotals {
            peaks: vec![3.5, f64::NEG_INFINITY],
            energy_scale: 12.0,
            deployment: Some(DeploymentTotals {
                motor_peak_force: 40.0,
                spread_at_first_lock: None,
                peak_lock_torque: 0.0,
                history: vec![(0.1, vec![0.5, 0.6]), (0.2, vec![0.55, 0.65])],
                best_before: vec![0.4, f64::NEG_INFINITY],
                drive: RecordedDrive {
                    spring_torque: vec![1.0, 2.0],
                    equivalent_force: vec![3.0, 4.0],
                    cable_tension: vec![5.0, 6.0],
                    attenuation: vec![0.9],
                    motor_force: 7.0,
                },
                stowage: None,
            }),
        }
    }

    #[test]
    fn the_section_round_trips_and_refuses_bad_values() {
        for t in [
            None,
            Some(RunTotals {
                deployment: None,
                ..sample()
            }),
            Some(sample()),
        ] {
            let mut b = Vec::new();
            write(&mut b, t.as_ref());
            let mut r = Cursor { b: &b, at: 0 };
            assert_eq!(read(&mut r).unwrap(), t);
            assert_eq!(r.at, b.len());
        }
        let mut bad = sample();
        bad.energy_scale = f64::NAN;
        assert!(check(&bad).unwrap_err().contains("energy scale"));
        let mut bad = sample();
        bad.deployment.as_mut().unwrap().history[1].1[0] = f64::INFINITY;
        assert!(check(&bad).unwrap_err().contains("history entry 1"));
        let mut bad = sample();
        bad.deployment.as_mut().unwrap().drive.attenuation[0] = 1e300;
        assert!(check(&bad).unwrap_err().contains("attenuations"));
        // A truncated section is an error, not a panic.
        let mut b = Vec::new();
        write(&mut b, Some(&sample()));
        for n in 0..b.len() {
            assert!(read(&mut Cursor { b: &b[..n], at: 0 }).is_err(), "{n}");
        }
    }
}
