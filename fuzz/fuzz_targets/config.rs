//! The config parser and validator on arbitrary text: an error naming the
//! file, or a config, never a panic.
#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("surface.obj"), "").unwrap();
    if let Ok(cfg) = isopanel::config::Config::parse(text, &dir.path().join("config.toml")) {
        // What check accepts serializes back.
        let _ = cfg.to_toml();
    }
});
