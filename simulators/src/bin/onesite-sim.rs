//! `onesite-sim`: runs the hardware simulators (skeleton).
#![forbid(unsafe_code)]

fn main() -> std::process::ExitCode {
    eprintln!("onesite-sim: the simulators are not built yet (issue 5)");
    std::process::ExitCode::from(2)
}
