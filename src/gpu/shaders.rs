//! Shader sources: the generated prelude followed by one kernel file of shaders/ and the
//! shared bodies it calls (shaders/*_body.wgsl: the element, gather and integration
//! arithmetic, used by both their own kernels and the persistent small-net kernel), and
//! their validation by naga (no GPU needed, so it runs in every test build).

/// Every kernel, by file stem under shaders/.
pub const KERNELS: [&str; 8] = [
    "element",
    "gather",
    "integrate",
    "mass_matvec",
    "chebyshev",
    "reduce_elements",
    "reduce_slots",
    "persistent",
];

/// The shared bodies (shaders/<name>_body.wgsl) each kernel calls.
fn bodies(name: &str) -> &'static [&'static str] {
    match name {
        "element" => &["element"],
        "gather" => &["gather"],
        "integrate" => &["integrate"],
        "persistent" => &["element", "gather", "integrate"],
        _ => &[],
    }
}

fn shared(name: &str) -> &'static str {
    match name {
        "element" => include_str!("../../shaders/element_body.wgsl"),
        "gather" => include_str!("../../shaders/gather_body.wgsl"),
        "integrate" => include_str!("../../shaders/integrate_body.wgsl"),
        other => panic!("no shared shader body named {other}"),
    }
}

fn body(name: &str) -> &'static str {
    match name {
        "element" => include_str!("../../shaders/element.wgsl"),
        "gather" => include_str!("../../shaders/gather.wgsl"),
        "integrate" => include_str!("../../shaders/integrate.wgsl"),
        "mass_matvec" => include_str!("../../shaders/mass_matvec.wgsl"),
        "chebyshev" => include_str!("../../shaders/chebyshev.wgsl"),
        "reduce_elements" => include_str!("../../shaders/reduce_elements.wgsl"),
        "reduce_slots" => include_str!("../../shaders/reduce_slots.wgsl"),
        "persistent" => include_str!("../../shaders/persistent.wgsl"),
        other => panic!("no shader named {other}"),
    }
}

/// Full WGSL source of a kernel: prelude + shaders/<name>.wgsl + the shared bodies it
/// calls (WGSL declarations may come in any order).
pub fn source(name: &str) -> String {
    let mut s = super::layout::prelude();
    s.push_str(body(name));
    for b in bodies(name) {
        s.push_str(shared(b));
    }
    s
}

/// Parses and validates a kernel with naga; returns the module for reflection.
pub fn validate(name: &str) -> Result<naga::Module, String> {
    let src = source(name);
    let module = naga::front::wgsl::parse_str(&src)
        .map_err(|e| format!("{name}.wgsl: {}", e.emit_to_string(&src)))?;
    naga::valid::Validator::new(
        naga::valid::ValidationFlags::all(),
        naga::valid::Capabilities::empty(),
    )
    .validate(&module)
    .map_err(|e| format!("{name}.wgsl: {}", e.emit_to_string(&src)))?;
    Ok(module)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::gpu::layout::struct_decls;

    #[test]
    fn every_shader_validates_with_naga() {
        for k in KERNELS {
            if let Err(e) = validate(k) {
                panic!("{e}");
            }
        }
    }

    /// Every Pod struct's size and field offsets equal naga's layout of its WGSL twin.
    #[test]
    fn pod_structs_match_naga_reflection() {
        let module = validate("element").expect("valid");
        let mut seen = 0;
        for d in struct_decls() {
            let (name, offsets, size) = (d.name, d.offsets, d.size);
            let (_, ty) = module
                .types
                .iter()
                .find(|(_, t)| t.name.as_deref() == Some(name))
                .unwrap_or_else(|| panic!("struct {name} missing from the prelude"));
            let naga::TypeInner::Struct { members, span } = &ty.inner else {
                panic!("{name} is not a struct");
            };
            assert_eq!(*span as usize, size, "{name}: size");
            assert_eq!(members.len(), offsets.len(), "{name}: field count");
            for (m, (field, off)) in members.iter().zip(&offsets) {
                assert_eq!(m.name.as_deref(), Some(*field), "{name}: field order");
                assert_eq!(m.offset as usize, *off, "{name}.{field}: offset");
            }
            seen += 1;
        }
        assert_eq!(seen, struct_decls().len());
    }
}
