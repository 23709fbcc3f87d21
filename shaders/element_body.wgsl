// Element forces of one ANCF cable element (src/net/element.rs, ported operation by
// operation so the f32 results track the CPU kernel's): the body shared by the
// element kernel (shaders/element.wgsl, a thread per element) and the persistent
// small-net kernel (shaders/persistent.wgsl), so both run the very same arithmetic.
// Uses the module-scope bindings params, elems, q_hi, q_lo, v, out, diss_acc, bad that each
// including shader declares. Twin: src/gpu/element.rs.
//
// `kind` selects the switches exactly as the CPU work items do (a constant at every call
// site: the KIND override or a literal): 0 green + bending, 1 green, 2 engineering +
// bending, 3 engineering. `local` is the substep inside the submission, `mode` the step
// record's mode.

fn dot3(a: vec3<f32>, b: vec3<f32>) -> f32 {
    return a.x * b.x + a.y * b.y + a.z * b.z;
}

fn cross3(a: vec3<f32>, b: vec3<f32>) -> vec3<f32> {
    return vec3<f32>(a.y * b.z - a.z * b.y, a.z * b.x - a.x * b.z, a.x * b.y - a.y * b.x);
}

fn comb(ka: f32, a: vec3<f32>, kb: f32, b: vec3<f32>, kc: f32, c: vec3<f32>) -> vec3<f32> {
    return ka * a + kb * b + kc * c;
}

fn load_q(s: u32) -> vec3<f32> {
    return vec3<f32>(q_hi[3u * s], q_hi[3u * s + 1u], q_hi[3u * s + 2u]);
}

fn load_q_lo(s: u32) -> vec3<f32> {
    return vec3<f32>(q_lo[3u * s], q_lo[3u * s + 1u], q_lo[3u * s + 2u]);
}

fn load_v(s: u32) -> vec3<f32> {
    return vec3<f32>(v[3u * s], v[3u * s + 1u], v[3u * s + 2u]);
}

fn element_at(i: u32, kind: u32, local: u32, mode: u32) {
    let green = kind < 2u;
    let bending = (kind % 2u) == 0u;
    let p = elems[i];
    // The chord from the two-float positions: the high parts of an element's two nodes
    // subtract exactly (Sterbenz: they lie within a factor 2 of each other), so the chord
    // keeps f32's relative precision however far the net has moved from the origin. From
    // the high parts alone it would err by ulp(x) (4e-6 m at x = 35 m: a strain error of
    // 3e-5 on a 0.125 m element, a tension noise that pumps the transverse modes of a
    // translating string; tests/gpu/long_horizon.rs). The kernel reads positions only
    // through this difference (translation invariance), as src/net/element.rs does.
    let chord = (load_q(p.slots[0]) - load_q(p.slots[2]))
        + (load_q_lo(p.slots[0]) - load_q_lo(p.slots[2]));
    let e1 = load_q(p.slots[1]);
    let e3 = load_q(p.slots[3]);
    let ed0 = load_v(p.slots[0]);
    let ed1 = load_v(p.slots[1]);
    let ed2 = load_v(p.slots[2]);
    let ed3 = load_v(p.slots[3]);

    let inv_l0 = 1.0 / p.l0;
    let delta = inv_l0 * chord;
    let delta_d = inv_l0 * (ed0 - ed2);
    var g_delta = vec3<f32>(0.0);
    var g_a = vec3<f32>(0.0);
    var g_b = vec3<f32>(0.0);
    var tension = 0.0;
    var energy = 0.0;
    var dissipation = 0.0;
    let bend_reg = 1e-12f * inv_l0 * inv_l0;
    for (var g = 0u; g < 5u; g++) {
        let ka = GA[g];
        let kb = GB[g];
        let kc = GC[g];
        let wt = GAUSS_W[g];
        let rx = comb(ka, delta, kb, e1, kc, e3);
        let rxd = comb(ka, delta_d, kb, ed1, kc, ed3);
        let rx2 = dot3(rx, rx);
        var eps: f32;
        var eps_rate: f32;
        var s_dir: f32;
        var stretch: f32;
        if green {
            eps = 0.5 * (rx2 - 1.0);
            eps_rate = dot3(rx, rxd);
            s_dir = 1.0;
            stretch = sqrt(rx2);
        } else {
            let s = sqrt(rx2);
            let inv_s = 1.0 / s;
            eps = s - 1.0;
            eps_rate = dot3(rx, rxd) * inv_s;
            s_dir = inv_s;
            stretch = s;
        }
        let act = 1.0 - p.tension_only + p.tension_only * select(0.0, 1.0, eps > 0.0);
        let n_el = p.ea * eps * act;
        let n_damp = p.ea * p.beta_axial * eps_rate * act;
        let n = n_el + n_damp;
        if green {
            tension += wt * (n * stretch);
        } else {
            tension += wt * n;
        }
        energy += wt * 0.5 * n_el * eps;
        dissipation += wt * n_damp * eps_rate;
        var pv = (n * s_dir) * rx;
        var mv = vec3<f32>(0.0);
        let kba = GBA[g];
        let kbb = GBB[g];
        let kbc = GBC[g];
        if bending {
            let rxx = inv_l0 * comb(kba, delta, kbb, e1, kbc, e3);
            let rxxd = inv_l0 * comb(kba, delta_d, kbb, ed1, kbc, ed3);
            let c = cross3(rx, rxx);
            let cc = dot3(c, c);
            let ginv = 1.0 / rx2;
            // kappa^2 = cc g^-p, p = 3 (Frenet) or 2 (material): as src/net/element.rs.
            let m = p.material_curvature;
            let gpinv = ginv * ginv * ginv * (1.0 + m * (rx2 - 1.0));
            let k2 = cc * gpinv;
            let two_gp = 2.0 * gpinv;
            var dk_drx = two_gp * cross3(rxx, c);
            let two_p = 6.0 - 2.0 * m;
            dk_drx += (-(two_p * k2 * ginv)) * rx;
            let dk_drxx = two_gp * cross3(c, rx);
            let k2_rate = dot3(dk_drx, rxd) + dot3(dk_drxx, rxxd);
            let d = p.beta_bending * p.ei * k2_rate / (4.0 * (k2 + bend_reg));
            let coef = 0.5 * p.ei + d;
            pv += coef * dk_drx;
            mv = coef * dk_drxx;
            energy += wt * 0.5 * p.ei * k2;
            dissipation += wt * d * k2_rate;
        }
        let m_l = inv_l0 * mv;
        g_delta += wt * (ka * pv + kba * m_l);
        g_a += wt * (kb * pv + kbb * m_l);
        g_b += wt * (kc * pv + kbc * m_l);
    }
    let l0 = p.l0;
    let f0 = -g_delta;
    let f1 = -l0 * g_a;
    let f2 = g_delta;
    let f3 = -l0 * g_b;
    var o: ElemOut;
    o.force = array<f32, 12>(f0.x, f0.y, f0.z, f1.x, f1.y, f1.z, f2.x, f2.y, f2.z, f3.x, f3.y, f3.z);
    o.tension = tension;
    o.energy = energy * l0;
    o.dissipation = dissipation * l0;
    o._pad = 0.0;
    out[i] = o;
    if mode == MODE_STEP {
        diss_acc[i] = kahan_add(diss_acc[i], o.dissipation * params.dt, params.one);
        // The CPU backend's divergence test (scan_elements), remembered per element.
        let broken = !is_finite_f32(o.energy) || !is_finite_f32(f0.x) || !is_finite_f32(f1.x)
            || !is_finite_f32(f3.z) || o.energy > p.energy_limit;
        if broken && bad[i] == NONE {
            bad[i] = local;
        }
    }
}
