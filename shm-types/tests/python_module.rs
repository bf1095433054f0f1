//! The committed Python module is the one the crate writes, and every layout table covers its type.

use shm_types::layout::{self, Element, LayoutError, Prim};
use std::path::Path;

#[test]
fn every_layout_table_covers_its_type_field_by_field() {
    let types = layout::types();
    layout::check(&types).unwrap();
    let pose = types.iter().find(|t| t.name == "VehiclePose").unwrap();
    assert_eq!(pose.type_name, "pilepose::VehiclePose.v1");
    assert_eq!((pose.size, pose.align), (72, 8));
    let names: Vec<_> = pose.fields.iter().map(|f| (f.name, f.offset)).collect();
    assert_eq!(
        names,
        [
            ("stamp_ns", 0),
            ("position", 8),
            ("orientation", 32),
            ("position_sigma_m", 64),
            ("flags", 68)
        ]
    );
}

#[test]
fn a_field_left_out_of_a_table_is_named() {
    let mut types = layout::types();
    let status = types.iter_mut().find(|t| t.name == "DaemonStatus").unwrap();
    status.fields.remove(3);
    assert_eq!(
        layout::check(&types),
        Err(LayoutError::Gap {
            ty: "DaemonStatus",
            field: "checksum_errors",
            expected: 24,
            actual: 32
        })
    );
    let mut types = layout::types();
    let beam = types.iter_mut().find(|t| t.name == "Beam").unwrap();
    // `echo` and `reserved` would fit in tail padding: the no-padding rule still sees them go.
    beam.fields.truncate(3);
    assert_eq!(
        layout::check(&types),
        Err(LayoutError::Short {
            ty: "Beam",
            fields_end: 10,
            size: 12
        })
    );
}

#[test]
fn a_struct_field_must_name_a_type_listed_before_it() {
    let mut types = layout::types();
    let n = types
        .iter()
        .position(|t| t.name == "AttackCandidates")
        .unwrap();
    types[n].fields.last_mut().unwrap().element = Element::Struct("DaemonStatus");
    assert_eq!(
        layout::check(&types),
        Err(LayoutError::UnknownElement {
            ty: "AttackCandidates",
            field: "candidates"
        })
    );
    types[n].fields.last_mut().unwrap().element = Element::Prim(Prim::U8);
    assert!(layout::check(&types).is_err());
}

/// The repository's root (this crate's parent).
fn repo_root() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR")).parent().unwrap()
}

#[test]
fn the_committed_python_module_is_the_generated_one() {
    let path = repo_root().join(shm_types::python::MODULE_PATH);
    let committed =
        std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let generated = shm_types::python::module();
    assert!(
        committed == generated,
        "{} is not what shm-types writes: run `{}`",
        path.display(),
        shm_types::python::REGENERATE
    );
    for t in layout::types() {
        assert!(generated.contains(&format!("class {}(ctypes.Structure):", t.name)));
        assert!(generated.contains(&format!("return \"{}\"", t.type_name)));
    }
}
