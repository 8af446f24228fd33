//! The `osteon` binary: see the library for the commands and exit codes.

fn main() -> std::process::ExitCode {
    std::process::ExitCode::from(osteon_cli::run(std::env::args_os()))
}
