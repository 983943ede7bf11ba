//! The `isopanel` binary: parse arguments, call the library, map errors to
//! exit status (see `cli::main`).

fn main() {
    std::process::exit(isopanel::cli::main());
}
