#![forbid(unsafe_code)]

fn main() -> std::process::ExitCode {
    crex_runtime::output::remove_temporaries_on_signal();
    let args: Vec<std::ffi::OsString> = std::env::args_os().collect();
    let code = crex_cli::run(
        args,
        &mut std::io::stdin().lock(),
        &mut std::io::stdout().lock(),
        &mut std::io::stderr().lock(),
    );
    std::process::ExitCode::from(code)
}
