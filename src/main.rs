//! The `isopanel` binary: parse arguments, call the library, map errors to
//! exit status (see `cli::main`).

/// mimalloc (its v2 series) backs its segments with transparent huge pages
/// where the kernel allows them (`madvise` mode): a cold `register` of a
/// 32×32 panel then takes ~190 page faults instead of ~5 000 (its ~20 MB
/// of fresh memory, mostly the Cholesky factors, in 4 KiB pages), about
/// 12 ms of its CPU; v3 kept more memory (60 MB peak against 42 MB) and ran
/// ~3 ms slower (`docs/performance.md`, "Cold registration"). Results do
/// not depend on the allocator.
#[global_allocator]
static GLOBAL: mimalloc::MiMalloc = mimalloc::MiMalloc;

fn main() {
    // `isopanel … | head`: a closed pipe ends the process quietly, as Unix
    // tools do, instead of a panic at the next print (Rust starts with
    // SIGPIPE ignored). A job cut short so leaves its temporary directory to
    // the next run's sweep, as after SIGKILL.
    #[cfg(unix)]
    // SAFETY: called first thing, before any thread exists.
    unsafe {
        libc::signal(libc::SIGPIPE, libc::SIG_DFL);
    }
    std::process::exit(isopanel::cli::main());
}
