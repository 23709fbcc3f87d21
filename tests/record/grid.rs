//! Records on the requested grid, in the solver (src/solver/grid.rs): two runs with
//! different dt, neither dividing the intervals, record every topic at the same times
//! t = k interval, and the interpolated values are what the closed form of the discrete
//! motion says they must be.

use hoopsim::record::read::Recording;
use hoopsim::record::sim_time_ns;
use hoopsim::solver::run::{Overrides, Prepared, RunOptions, execute_with};
use std::sync::atomic::AtomicBool;

use super::common::TempPath;

const INTERVAL: f64 = 1e-3;
const POSITIONS: f64 = 4e-3;
const DURATION: f64 = 0.02;
const G: f64 = 9.81;
const V0: [f64; 3] = [0.3, 0.0, 2.0];

/// A free, unstrained cable (1 m, 4 elements) launched at `V0` under gravity: no force
/// but gravity ever acts (every node accelerates alike, the cable stays straight and
/// unstrained), so every node moves as the discrete scheme integrates a constant
/// acceleration.
fn falling_cable() -> String {
    format!(
        r#"[simulation]
duration = {DURATION}
gravity = [0.0, 0.0, -{G}]

[output]
interval = {INTERVAL}
positions_interval = {POSITIONS}
scene_interval = 0

[[material]]
name = "m"
EA = 1.0e4
rhoA = 0.1

[[group]]
name = "g"
material = "m"

[[cable]]
name = "c"
group = "g"
points = [[-0.5, 0.0, 1.0], [0.5, 0.0, 1.0]]
elements = 4

[[initial_velocity]]
cable = "c"
velocity = [{}, {}, {}]

[[probe]]
name = "mid"
cable = "c"
at = 0.5
"#,
        V0[0], V0[1], V0[2]
    )
}

/// Records the falling cable with step `dt` and returns the recording.
fn record(dt: f64, tag: &str) -> (Recording, TempPath) {
    let out = TempPath::new(tag);
    let prep = Prepared::from_text(
        &falling_cable(),
        &Overrides {
            dt: Some(dt),
            ..Overrides::default()
        },
    )
    .expect("valid scenario");
    let mut backend = prep.cpu_backend().expect("backend");
    execute_with(
        &prep,
        backend.as_mut(),
        Some(&out.path),
        &AtomicBool::new(false),
        false,
        &RunOptions::default(),
    )
    .expect("run");
    (Recording::open(&out.path).expect("readable"), out)
}

/// (log time [ns], node positions) of every `/net/positions` message.
fn clouds(rec: &Recording) -> Vec<(u64, Vec<[f64; 3]>)> {
    rec.topics[hoopsim::record::POSITIONS_TOPIC]
        .messages
        .iter()
        .map(|(ns, payload)| {
            let cloud: foxglove::messages::PointCloud =
                prost::Message::decode(payload.as_slice()).expect("a point cloud");
            let nodes = hoopsim::record::scene::cloud_positions(&cloud).expect("x, y, z");
            (*ns, nodes)
        })
        .collect()
}

/// The grid times k `interval` up to `end`, as the recorder stamps them (k as f64 times the
/// interval, so the comparison is exact).
fn grid(interval: f64, end: f64) -> Vec<f64> {
    (0..)
        .map(|k| k as f64 * interval)
        .take_while(|t| *t <= end + 1e-12)
        .collect()
}

/// Two runs, dt = 7.3e-5 and 1.13e-4 s (neither divides 1 ms or 4 ms, and their step
/// ends never land on those grids within the 1e-9-step tolerance: no grid time is a step
/// end), record the probe, the tensions, the energy and the point cloud at exactly
/// t = k x 1 ms (k x 4 ms for the cloud): the same times in both runs, plus the final
/// state at the run's own end time (ceil(duration / dt) dt >= duration). The values:
/// symplectic Euler (v += dt a, then q += dt v) under a constant acceleration -g gives,
/// at step n (t = n dt), v_n = v0 - g t and z_n = z0 + v0 t - g t (t + dt) / 2, a
/// quadratic in t with second derivative -g. The record at a grid time t between the
/// step ends t_a < t < t_b is the linear interpolant of the two samples, so
/// - vz(t) = v0z - g t exactly (vz is affine in t), to rounding: 1e-12 m/s allows
///   ~1e4 ulp of the 2 m/s values;
/// - z(t) = z0 + v0z t - g t (t + dt) / 2 - g (t - t_a)(t_b - t) / 2, the chord's
///   exact offset from a parabola, to rounding: 1e-12 m on 1 m values.
///
/// Both errors a wrong bracket or weight would make are far above these bounds: a
/// record taken at the nearest step end instead is off by up to |v| dt / 2 ~ 1e-4 m and
/// g dt / 2 ~ 5e-4 m/s, a bracket one step off by ~g dt^2 ~ 1e-7 m.
#[test]
fn two_dt_record_at_the_same_grid_times() {
    let z0 = 1.0;
    let mut all_times = Vec::new();
    for (dt, tag) in [(7.3e-5, "grid-a.mcap"), (1.13e-4, "grid-b.mcap")] {
        let (rec, _file) = record(dt, tag);
        let n = (DURATION / dt - 1e-9).ceil();
        let end = n * dt;
        let mut expected = grid(INTERVAL, end);
        if (end / INTERVAL - (end / INTERVAL).round()).abs() > 1e-9 {
            expected.push(end);
        }
        for (topic, field) in [
            ("/probe/mid", "z"),
            ("/tension/g", "mean"),
            ("/energy", "kinetic"),
        ] {
            let times: Vec<f64> = rec
                .series(topic, field)
                .expect(topic)
                .iter()
                .map(|p| p.0)
                .collect();
            assert_eq!(times, expected, "dt = {dt}: {topic} record times");
        }
        let cloud: Vec<u64> = clouds(&rec).iter().map(|(ns, _)| *ns).collect();
        let mut cloud_expected = grid(POSITIONS, end);
        cloud_expected.push(end);
        let cloud_expected: Vec<u64> = cloud_expected.into_iter().map(sim_time_ns).collect();
        assert_eq!(cloud, cloud_expected, "dt = {dt}: /net/positions times");
        let z = rec.series("/probe/mid", "z").unwrap();
        let vz = rec.series("/probe/mid", "vz").unwrap();
        let (mut worst_z, mut worst_v) = (0.0f64, 0.0f64);
        for ((t, z), (_, vz)) in z.iter().zip(&vz) {
            let ta = (t / dt).floor() * dt;
            let tb = ta + dt;
            let on_step = (t / dt - (t / dt).round()).abs() < 1e-9;
            let chord = if on_step {
                0.0
            } else {
                G * (t - ta) * (tb - t) / 2.0
            };
            let exact_z = z0 + V0[2] * t - G * t * (t + dt) / 2.0 - chord;
            worst_z = worst_z.max((z - exact_z).abs());
            worst_v = worst_v.max((vz - (V0[2] - G * t)).abs());
        }
        eprintln!(
            "dt = {dt}: |z - closed form| <= {worst_z:.1e} m, |vz - closed form| <= {worst_v:.1e} m/s"
        );
        assert!(
            worst_z < 1e-12,
            "dt = {dt}: z off the interpolated closed form by {worst_z}"
        );
        assert!(
            worst_v < 1e-12,
            "dt = {dt}: vz off the closed form by {worst_v}"
        );
        // The cloud's nodes follow the same motion; its coordinates are f32 rounded to
        // 2^-12 of the frame's extent (2.4e-4 m here, more than a step's motion), so
        // this checks the motion to 1e-3 m, not the interpolation (its times are checked
        // exactly above).
        for (ns, nodes) in clouds(&rec) {
            let t = ns as f64 * 1e-9;
            let exact = z0 + V0[2] * t - G * t * (t + dt) / 2.0;
            for p in nodes {
                assert!(
                    (p[2] - exact).abs() < 1e-3 + G * dt * dt,
                    "cloud z {} at {t} vs {exact}",
                    p[2]
                );
            }
        }
        all_times.push(z.iter().map(|p| p.0).collect::<Vec<_>>());
    }
    // Both runs' grid records fall at the very same times; only the final state differs.
    let common = grid(INTERVAL, DURATION);
    for times in &all_times {
        assert_eq!(&times[..common.len()], &common[..]);
    }
}
