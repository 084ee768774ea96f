fn main() -> std::process::ExitCode {
    gapless::cli::main()
}
