//! The OBJ readers on arbitrary bytes: an error or a mesh, never a panic.
#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("surface.obj");
    std::fs::write(&path, data).unwrap();
    if let Ok(m) = isopanel::mesh::io::read_obj(&path) {
        assert!(m.vertices.iter().all(|p| p.iter().all(|x| x.is_finite())));
        assert!(m.faces.iter().flatten().all(|&i| i < m.vertices.len()));
    }
    let _ = isopanel::mesh::io::read_obj_grid(&path);
});
