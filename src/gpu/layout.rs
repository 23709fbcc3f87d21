//! The one source of every constant and struct layout shared by Rust and WGSL.
//!
//! Each GPU struct is declared once, through [`gpu_struct!`], which expands to a
//! `#[repr(C)]` Pod struct for the host and to its WGSL declaration text; [`prelude`]
//! puts those declarations and the shared constants (workgroup sizes, sentinels, modes and
//! the Gauss-point coefficients of the element) in front of every shader. A unit test
//! checks each struct's size and field offsets against naga's reflection of the WGSL twin,
//! so a WGSL alignment rule that repr(C) does not follow cannot slip through.

use crate::net::element::{GAUSS_W, GAUSS_XI};

/// Invocations per workgroup of the per-element and per-slot kernels.
pub const WG: u32 = 64;
/// Invocations per workgroup of the reductions (one segment per workgroup).
pub const RWG: u32 = 256;
/// "No index" sentinel (no pin, no anchor, no failure).
pub const NONE: u32 = u32::MAX;
/// Step record mode: a real substep (accumulate energies, reactions, failure flags).
pub const MODE_STEP: u32 = 0;
/// Step record mode: evaluate forces and accelerations only (energies, diagnostics).
pub const MODE_EVAL: u32 = 1;
/// Step record mode: reductions that also consume (zero) the accumulators.
pub const MODE_CONSUME: u32 = 2;
/// Substeps one dispatch of the persistent small-net kernel runs at most (the `PCHUNK`
/// of shaders/persistent.wgsl; see src/gpu/persistent.rs for why it is bounded).
pub const PERSISTENT_SUBSTEPS: u32 = 512;
/// Pin mode: eliminated slot following its prescribed motion.
pub const PIN_FIXED: u32 = 0;
/// Pin mode: spring-damper towards the prescribed point.
pub const PIN_PENALTY: u32 = 1;

/// A Rust type with a WGSL spelling of the same size and layout.
pub trait WgslType {
    /// The WGSL type name.
    fn wgsl() -> String;
}

impl WgslType for f32 {
    fn wgsl() -> String {
        "f32".into()
    }
}
impl WgslType for u32 {
    fn wgsl() -> String {
        "u32".into()
    }
}
impl<const N: usize> WgslType for [f32; N] {
    fn wgsl() -> String {
        format!("array<f32, {N}>")
    }
}
impl<const N: usize> WgslType for [u32; N] {
    fn wgsl() -> String {
        format!("array<u32, {N}>")
    }
}

/// A 16-byte aligned u32 4-vector (WGSL `vec4<u32>`, allowed in uniform buffers where
/// `array<u32, 4>` is not).
#[repr(C, align(16))]
#[derive(Clone, Copy, Debug, Default, PartialEq, bytemuck::Pod, bytemuck::Zeroable)]
pub struct Vec4U(pub [u32; 4]);

impl WgslType for Vec4U {
    fn wgsl() -> String {
        "vec4<u32>".into()
    }
}

/// A host struct with a WGSL twin.
pub trait GpuStruct: bytemuck::Pod {
    /// Struct name (the same in both languages).
    const NAME: &'static str;
    /// The WGSL declaration.
    fn wgsl_decl() -> String;
    /// (field name, byte offset) in declaration order, as Rust lays them out.
    fn field_offsets() -> Vec<(&'static str, usize)>;
}

/// Declares a struct once for both languages.
macro_rules! gpu_struct {
    ($(#[$m:meta])* $name:ident { $($(#[$fm:meta])* $field:ident : $ty:ty),* $(,)? }) => {
        $(#[$m])*
        #[repr(C)]
        #[derive(Clone, Copy, Debug, Default, PartialEq, bytemuck::Pod, bytemuck::Zeroable)]
        pub struct $name {
            $($(#[$fm])* pub $field: $ty),*
        }
        impl GpuStruct for $name {
            const NAME: &'static str = stringify!($name);
            fn wgsl_decl() -> String {
                let mut s = format!("struct {} {{\n", stringify!($name));
                $(s += &format!("    {}: {},\n", stringify!($field), <$ty as WgslType>::wgsl());)*
                s += "}\n";
                s
            }
            fn field_offsets() -> Vec<(&'static str, usize)> {
                vec![$((stringify!($field), std::mem::offset_of!($name, $field))),*]
            }
        }
    };
}

gpu_struct!(
    /// Uniform parameters of the whole net (constant except `anchor_dt0`).
    Params {
        /// Elements.
        n_elements: u32,
        /// Slots.
        n_slots: u32,
        /// Pins.
        n_pins: u32,
        /// Anchors.
        n_anchors: u32,
        /// Substep [s].
        dt: f32,
        /// Mass-proportional damping [1/s].
        alpha: f32,
        /// dt / 2 (rounded from f64, as the CPU does), for the synchronised velocity.
        half_dt: f32,
        /// Time since the anchor targets were set, at local substep 0 [s].
        anchor_dt0: f32,
        /// Always 1.0, but unknown to the shader compiler: multiplying a compensated
        /// sum's intermediate by it keeps drivers that simplify (a + b) - a to b (Mesa's
        /// inexact algebraic passes do, as naga emits no NoContraction) from deleting the
        /// compensation.
        one: f32,
        /// 1 when the mass is consistent (Chebyshev solve), 0 for lumped.
        consistent: u32,
        /// 1 / theta of the Chebyshev iteration (theta: centre of the spectrum bounds).
        inv_theta: f32,
        /// Substeps the persistent kernel runs in its one dispatch (this submission's K).
        substeps: u32,
        /// First internal element of each kind (green+bending, green, engineering+bending,
        /// engineering).
        kind_begin: Vec4U,
        /// One past the last internal element of each kind.
        kind_end: Vec4U,
    }
);

gpu_struct!(
    /// Per-substep record, bound with a dynamic offset (one per dispatch).
    StepRec {
        /// Substep index inside the submission.
        local: u32,
        /// MODE_STEP, MODE_EVAL or MODE_CONSUME.
        mode: u32,
        /// Padding.
        _pad0: u32,
        /// Padding.
        _pad1: u32,
    }
);

gpu_struct!(
    /// Static parameters of one element (internal, kind-sorted order).
    ElemParams {
        /// Slots [r_a, r_a,x, r_b, r_b,x].
        slots: [u32; 4],
        /// Stress-free length [m].
        l0: f32,
        /// EA [N].
        ea: f32,
        /// EI [N m^2] (0 without bending).
        ei: f32,
        /// Axial Kelvin-Voigt time [s].
        beta_axial: f32,
        /// Bending Kelvin-Voigt time [s].
        beta_bending: f32,
        /// 1 for tension-only, else 0.
        tension_only: f32,
        /// Strain energy above which the step counts as diverged [J] (50 (EA L0 + EI/L0)).
        energy_limit: f32,
        /// rhoA L0 / 420: the factor of the element's consistent mass matrix [kg].
        mass_m: f32,
        /// 1 for the material curvature |r_x x r_xx| / |r_x|^2, 0 for Frenet.
        material_curvature: f32,
        /// Padding to 64 bytes.
        _pad0: f32,
        /// Padding.
        _pad1: f32,
        /// Padding.
        _pad2: f32,
    }
);

gpu_struct!(
    /// One element evaluation.
    ElemOut {
        /// Generalized force on [r_a, r_a,x, r_b, r_b,x], component-major per slot.
        force: [f32; 12],
        /// Mean axial force [N].
        tension: f32,
        /// Strain energy [J].
        energy: f32,
        /// Damping power [W].
        dissipation: f32,
        /// Padding to 64 bytes.
        _pad: f32,
    }
);

gpu_struct!(
    /// Per-slot static data.
    SlotInfo {
        /// Lumped mass [kg or kg m^2] (also at fixed slots, for the kinetic energy); for the
        /// consistent mass the diagonal of M.
        mass: f32,
        /// 1 / mass at free slots, 0 at fixed slots (consistent mass: the Jacobi
        /// preconditioner 1 / M_ss).
        inv_mass: f32,
        /// Pin index or NONE.
        pin: u32,
        /// Anchor index or NONE.
        anchor: u32,
        /// Range of this slot's entries in the incidence list.
        inc_begin: u32,
        /// See `inc_begin`.
        inc_end: u32,
        /// Range of this slot's point loads.
        load_begin: u32,
        /// See `load_begin`.
        load_end: u32,
    }
);

gpu_struct!(
    /// A point load and its active substep window in the current submission.
    LoadInfo {
        /// Force [N].
        force: [f32; 3],
        /// First active local substep.
        first: u32,
        /// One past the last active local substep.
        end: u32,
    }
);

gpu_struct!(
    /// A pin's enforcement.
    PinInfo {
        /// PIN_FIXED or PIN_PENALTY.
        mode: u32,
        /// 1 when the target moves (its table has a row per substep), else 0.
        moving: u32,
        /// Penalty stiffness [N/m].
        stiffness: f32,
        /// Penalty damping [N s/m].
        damping: f32,
    }
);

gpu_struct!(
    /// A pin target: value (two-float), rate. Fixed pins hold their value at t_{n+1},
    /// penalty pins at t_n (what each use needs).
    PinTarget {
        /// High part of the value.
        x_hi: [f32; 3],
        /// Low part of the value.
        x_lo: [f32; 3],
        /// Rate.
        xd: [f32; 3],
        /// Second rate at t_n (fixed pins: the prescribed acceleration).
        xdd: [f32; 3],
    }
);

gpu_struct!(
    /// Coefficients of one Chebyshev iteration: d <- c1 d + c2 z.
    IterRec {
        /// Weight of the previous direction.
        c1: f32,
        /// Weight of the preconditioned residual.
        c2: f32,
        /// Padding.
        _pad0: f32,
        /// Padding.
        _pad1: f32,
    }
);

gpu_struct!(
    /// An anchor spring-damper.
    AnchorInfo {
        /// Stiffness [N/m].
        stiffness: f32,
        /// Damping [N s/m].
        damping: f32,
    }
);

gpu_struct!(
    /// An anchor target p + pv (t - t0), p in two-float.
    AnchorTarget {
        /// High part of p.
        p_hi: [f32; 3],
        /// Low part of p.
        p_lo: [f32; 3],
        /// Velocity.
        pv: [f32; 3],
    }
);

gpu_struct!(
    /// One reduction segment of elements (up to RWG elements of one group).
    ElemSeg {
        /// Group index.
        group: u32,
        /// Range in the group-sorted element list.
        begin: u32,
        /// See `begin`.
        end: u32,
        /// Padding.
        _pad: u32,
    }
);

gpu_struct!(
    /// Reduction of one element segment.
    ElemSegOut {
        /// Sum of tensions [N].
        t_sum: f32,
        /// Largest tension [N].
        t_max: f32,
        /// Smallest tension [N].
        t_min: f32,
        /// Strain energy [J].
        energy: f32,
        /// Dissipated energy accumulated since the last consume [J].
        dissipated: f32,
        /// Earliest failing local substep (NONE if none).
        bad_step: u32,
        /// Internal index of the element that failed first.
        bad_elem: u32,
        /// Padding.
        _pad: u32,
    }
);

gpu_struct!(
    /// Reduction of one block of RWG slots.
    SlotSegOut {
        /// Dissipated energy (mass damping, penalty damping) since the last consume [J].
        dissipated: f32,
        /// Work of point loads since the last consume [J].
        work: f32,
        /// Kinetic energy with the synchronised velocity [J].
        kinetic: f32,
        /// Gravity potential [J].
        gravity: f32,
        /// Penalty energy of pins and anchors [J].
        penalty: f32,
        /// Padding.
        _pad0: f32,
        /// Padding.
        _pad1: f32,
        /// Padding.
        _pad2: f32,
    }
);

/// WGSL float literal of an f32 (shortest round-trip digits, so it parses to the same bits).
fn lit(x: f32) -> String {
    let s = format!("{x:?}");
    if s.contains(['.', 'e']) {
        format!("{s}f")
    } else {
        format!("{s}.0f")
    }
}

fn f32_array(name: &str, v: impl Iterator<Item = f64>) -> String {
    let items: Vec<String> = v.map(|x| lit(x as f32)).collect();
    format!(
        "const {name} = array<f32, {}>({});\n",
        items.len(),
        items.join(", ")
    )
}

/// One shared struct as both languages see it.
pub struct StructDecl {
    /// Name.
    pub name: &'static str,
    /// WGSL declaration.
    pub wgsl: String,
    /// Rust (field, offset) pairs.
    pub offsets: Vec<(&'static str, usize)>,
    /// Rust size.
    pub size: usize,
}

/// Declarations of every shared struct, in dependency order.
pub fn struct_decls() -> Vec<StructDecl> {
    fn one<T: GpuStruct>() -> StructDecl {
        StructDecl {
            name: T::NAME,
            wgsl: T::wgsl_decl(),
            offsets: T::field_offsets(),
            size: std::mem::size_of::<T>(),
        }
    }
    vec![
        one::<Params>(),
        one::<StepRec>(),
        one::<ElemParams>(),
        one::<ElemOut>(),
        one::<SlotInfo>(),
        one::<LoadInfo>(),
        one::<PinInfo>(),
        one::<PinTarget>(),
        one::<IterRec>(),
        one::<AnchorInfo>(),
        one::<AnchorTarget>(),
        one::<ElemSeg>(),
        one::<ElemSegOut>(),
        one::<SlotSegOut>(),
    ]
}

/// The WGSL prelude put in front of every shader: constants, Gauss coefficients (computed
/// in f64 and rounded to f32 exactly as the CPU kernel's `T::splat` does) and structs.
pub fn prelude() -> String {
    let mut s = String::from("// Generated by src/gpu/layout.rs: do not edit in a shader.\n");
    s += &format!("const WG: u32 = {WG}u;\nconst RWG: u32 = {RWG}u;\n");
    s += &format!("const NONE: u32 = {NONE}u;\n");
    s += &format!("const PCHUNK: u32 = {PERSISTENT_SUBSTEPS}u;\n");
    s += &format!(
        "const MODE_STEP: u32 = {MODE_STEP}u;\nconst MODE_EVAL: u32 = {MODE_EVAL}u;\nconst MODE_CONSUME: u32 = {MODE_CONSUME}u;\n"
    );
    s += &format!(
        "const PIN_FIXED: u32 = {PIN_FIXED}u;\nconst PIN_PENALTY: u32 = {PIN_PENALTY}u;\n"
    );
    let xi = GAUSS_XI;
    s += &f32_array("GAUSS_W", GAUSS_W.iter().copied());
    s += &f32_array("GA", xi.iter().map(|&x| 6.0 * x * x - 6.0 * x));
    s += &f32_array("GB", xi.iter().map(|&x| 1.0 - 4.0 * x + 3.0 * x * x));
    s += &f32_array("GC", xi.iter().map(|&x| 3.0 * x * x - 2.0 * x));
    s += &f32_array("GBA", xi.iter().map(|&x| 12.0 * x - 6.0));
    s += &f32_array("GBB", xi.iter().map(|&x| 6.0 * x - 4.0));
    s += &f32_array("GBC", xi.iter().map(|&x| 6.0 * x - 2.0));
    for d in struct_decls() {
        s += &d.wgsl;
    }
    s += "fn is_finite_f32(x: f32) -> bool {\n    return (bitcast<u32>(x) & 0x7f800000u) != 0x7f800000u;\n}\n";
    s += "// Compensated (Kahan) accumulation of x into the pair (sum, carry); value = sum - carry.\n";
    s += "// `one` is Params.one (1.0 at run time): it hides t = sum + y from algebraic simplification.\n";
    s += "fn kahan_add(acc: vec2<f32>, x: f32, one: f32) -> vec2<f32> {\n    let y = x - acc.y;\n    let t = (acc.x + y) * one;\n    return vec2<f32>(t, (t - acc.x) - y);\n}\n";
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn float_literals_round_trip() {
        for x in [0.5f32, 1.0, -6.0, 0.046_910_077, 1e-12, 0.118_463_44] {
            let l = lit(x);
            let parsed: f32 = l.trim_end_matches('f').parse().unwrap();
            assert_eq!(parsed.to_bits(), x.to_bits(), "{l}");
        }
    }

    #[test]
    fn gauss_coefficients_match_the_cpu_kernel() {
        // The CPU kernel forms the coefficients in f64 and rounds each with T::splat.
        let p = prelude();
        let xi = GAUSS_XI[0];
        assert!(p.contains(&lit((6.0 * xi * xi - 6.0 * xi) as f32)));
    }
}
