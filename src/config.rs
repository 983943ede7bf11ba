//! The project config (TOML), one per job.
