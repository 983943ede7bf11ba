//! The mesh readers on arbitrary bytes: OBJ (triangle mesh and quad grid)
//! and STL (ASCII and binary) each give an error or a mesh of finite points
//! with indices in range, never a panic. One target for all three, since
//! they read the same file the same way.
#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("surface");
    std::fs::write(&path, data).unwrap();
    let finite = |v: &[isopanel::Vec3]| v.iter().all(|p| p.iter().all(|x| x.is_finite()));
    if let Ok(m) = isopanel::mesh::io::read_obj(&path) {
        assert!(finite(&m.vertices));
        assert!(m.faces.iter().flatten().all(|&i| i < m.vertices.len()));
    }
    let _ = isopanel::mesh::io::read_obj_grid(&path);
    if let Ok(m) = isopanel::mesh::io::read_stl(&path) {
        assert!(finite(&m.vertices));
        assert!(m.triangles.iter().flatten().all(|&i| i < m.vertices.len()));
    }
});
