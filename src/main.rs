//! `onesite`: the acquisition daemon and its command-line tools. A thin `main`: everything
//! happens in [`onesite::cli::run`].
#![forbid(unsafe_code)]

fn main() -> std::process::ExitCode {
    onesite::cli::run()
}
