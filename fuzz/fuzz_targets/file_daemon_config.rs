//! The daemon configuration file (`onesite.toml`) from text.
#![no_main]
use libfuzzer_sys::fuzz_target;
use onesite::daemon::config::Config;

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    if let Err(e) = Config::parse(text, std::path::Path::new("fuzz.toml")) {
        let _ = e.to_string();
    }
});
