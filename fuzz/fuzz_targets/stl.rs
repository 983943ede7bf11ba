//! The STL reader (ASCII and binary) on arbitrary bytes: an error or a
//! mesh of finite points, never a panic.
#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("reference.stl");
    std::fs::write(&path, data).unwrap();
    if let Ok(m) = isopanel::mesh::io::read_stl(&path) {
        assert!(m.vertices.iter().all(|p| p.iter().all(|x| x.is_finite())));
        assert!(m.triangles.iter().flatten().all(|&i| i < m.vertices.len()));
    }
});
