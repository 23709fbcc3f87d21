// Integration update of one slot. Phase 0 (lumped mass) adds the penalty pin and anchor
// forces, then symplectic Euler
//   v += dt (f / m - alpha v);   q += dt v
// with q held as a two-float (q_hi + q_lo) so that increments below the f32 resolution of
// q are not lost over long horizons. Fixed pins take their prescribed value and rate at
// t_{n+1}. In MODE_EVAL only the acceleration is written (energies, diagnostics).
// The consistent mass splits this around the Chebyshev solve: phase 1 adds the penalty
// and anchor forces into f (the right-hand side) and writes the prescribed accelerations
// of fixed slots into `accel`; phase 2 applies the update with the solved `accel`.
// The body shared by the integrate kernel (shaders/integrate.wgsl, `phase` = its PHASE
// override) and the persistent small-net kernel (shaders/persistent.wgsl, phase 0).
// Uses the bindings params, slots, pins, pin_table, anchors, anchor_tg, f, q_hi, q_lo, v,
// accel, slot_diss, anchor_acc, mv. Twin: src/gpu/integrate.rs.

// (hi, lo) + d as a two-float, renormalised so |lo| <= ulp(hi) / 2. Fast two-sum of the
// larger and the smaller of (hi, d) gives the exact rounding error of hi + d; the sums
// are multiplied by `one` (Params.one = 1.0, unknown to the compiler) so that no
// driver can rewrite (a + b) - a as b and drop the compensation.
fn two_float_add(hi: f32, lo: f32, d: f32, one: f32) -> vec2<f32> {
    let big = select(d, hi, abs(hi) >= abs(d));
    let small = select(hi, d, abs(hi) >= abs(d));
    let s = (big + small) * one;
    let err = small - (s - big);
    let lo2 = lo + err;
    let h = (s + lo2) * one;
    return vec2<f32>(h, lo2 - (h - s));
}

fn pin_row(p: u32, local: u32) -> u32 {
    if pins[p].moving != 0u {
        return local * params.n_pins + p;
    }
    return p;
}

fn update(s: u32, qh: vec3<f32>, ql: vec3<f32>, vel: vec3<f32>, a: vec3<f32>) {
    for (var c = 0u; c < 3u; c++) {
        let vn = vel[c] + params.dt * (a[c] - params.alpha * vel[c]);
        let qn = two_float_add(qh[c], ql[c], params.dt * vn, params.one);
        v[3u * s + c] = vn;
        q_hi[3u * s + c] = qn.x;
        q_lo[3u * s + c] = qn.y;
    }
}

fn hold(s: u32, tg: PinTarget) {
    for (var c = 0u; c < 3u; c++) {
        q_hi[3u * s + c] = tg.x_hi[c];
        q_lo[3u * s + c] = tg.x_lo[c];
        v[3u * s + c] = tg.xd[c];
    }
}

fn integrate_at(s: u32, phase: u32, local: u32, mode: u32) {
    let info = slots[s];
    let qh = vec3<f32>(q_hi[3u * s], q_hi[3u * s + 1u], q_hi[3u * s + 2u]);
    let ql = vec3<f32>(q_lo[3u * s], q_lo[3u * s + 1u], q_lo[3u * s + 2u]);
    let vel = vec3<f32>(v[3u * s], v[3u * s + 1u], v[3u * s + 2u]);
    var fixed = false;
    var fixed_target: PinTarget;
    if info.pin != NONE && pins[info.pin].mode == PIN_FIXED {
        fixed = true;
        fixed_target = pin_table[pin_row(info.pin, local)];
    }
    if phase == 2u {
        if mode != MODE_STEP {
            return;
        }
        if fixed {
            hold(s, fixed_target);
        } else {
            update(s, qh, ql, vel, vec3<f32>(accel[3u * s], accel[3u * s + 1u], accel[3u * s + 2u]));
        }
        return;
    }
    var force = vec3<f32>(f[3u * s], f[3u * s + 1u], f[3u * s + 2u]);
    var pen_power = 0.0;
    if info.pin != NONE && !fixed {
        let pin = pins[info.pin];
        let tg = pin_table[pin_row(info.pin, local)];
        for (var c = 0u; c < 3u; c++) {
            let rel_v = tg.xd[c] - vel[c];
            let fc = pin.stiffness * ((tg.x_hi[c] - qh[c]) + (tg.x_lo[c] - ql[c])) + pin.damping * rel_v;
            force[c] += fc;
            pen_power += pin.damping * rel_v * rel_v;
        }
    }
    if info.anchor != NONE {
        let an = anchors[info.anchor];
        let tg = anchor_tg[info.anchor];
        let adt = params.anchor_dt0 + f32(local) * params.dt;
        var fa = vec3<f32>(0.0);
        for (var c = 0u; c < 3u; c++) {
            let rel_v = tg.pv[c] - vel[c];
            let d = (tg.p_hi[c] - qh[c]) + (tg.p_lo[c] - ql[c]) + tg.pv[c] * adt;
            fa[c] = an.stiffness * d + an.damping * rel_v;
            pen_power += an.damping * rel_v * rel_v;
        }
        force += fa;
        if mode == MODE_STEP {
            let b = 6u * info.anchor;
            for (var c = 0u; c < 3u; c++) {
                let r = kahan_add(vec2<f32>(anchor_acc[b + c], anchor_acc[b + 3u + c]), fa[c], params.one);
                anchor_acc[b + c] = r.x;
                anchor_acc[b + 3u + c] = r.y;
            }
        }
    }
    if phase == 1u {
        f[3u * s] = force.x;
        f[3u * s + 1u] = force.y;
        f[3u * s + 2u] = force.z;
        if fixed {
            accel[3u * s] = fixed_target.xdd[0];
            accel[3u * s + 1u] = fixed_target.xdd[1];
            accel[3u * s + 2u] = fixed_target.xdd[2];
        }
        if mode == MODE_STEP {
            var damp_power = pen_power;
            if params.alpha != 0.0 {
                let m = vec3<f32>(mv[3u * s], mv[3u * s + 1u], mv[3u * s + 2u]);
                damp_power += params.alpha * (vel.x * m.x + vel.y * m.y + vel.z * m.z);
            }
            if damp_power != 0.0 {
                slot_diss[s] = kahan_add(slot_diss[s], damp_power * params.dt, params.one);
            }
        }
        return;
    }
    let a = force * info.inv_mass;
    if mode != MODE_STEP {
        if fixed {
            accel[3u * s] = 0.0;
            accel[3u * s + 1u] = 0.0;
            accel[3u * s + 2u] = 0.0;
        } else {
            accel[3u * s] = a.x;
            accel[3u * s + 1u] = a.y;
            accel[3u * s + 2u] = a.z;
        }
        return;
    }
    let damp_power = params.alpha * info.mass * (vel.x * vel.x + vel.y * vel.y + vel.z * vel.z) + pen_power;
    if damp_power != 0.0 {
        slot_diss[s] = kahan_add(slot_diss[s], damp_power * params.dt, params.one);
    }
    if fixed {
        hold(s, fixed_target);
        return;
    }
    update(s, qh, ql, vel, a);
}
