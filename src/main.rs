//! `flatbed`: the command line of the flatness-based FTC testbed, on the built-in systems.

fn main() -> std::process::ExitCode {
    flatbed::cli::main_with(flatbed::systems::Registry::builtin())
}
