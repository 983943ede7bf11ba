//! The `isopanel` binary: parse arguments, call the library, map errors to
//! exit status (0 ok, 1 completed with failing panels, 2 bad input or config).

fn main() {
    std::process::exit(isopanel::cli::main());
}
