//! Reports to gpsd's wire form: one JSON object, `class` first, then the members in gpsd's
//! order, absent ones left out, terminated by CR LF as gpsd does.

use serde::Serialize;

use crate::report::Report;

#[derive(Serialize)]
struct Tagged<'a, T: Serialize> {
    class: &'a str,
    #[serde(flatten)]
    body: &'a T,
}

fn line<T: Serialize>(class: &str, body: &T) -> String {
    let mut s = serde_json::to_string(&Tagged { class, body }).unwrap_or_default();
    s.push_str("\r\n");
    s
}

/// One report as gpsd sends it, CR LF included. [`Report::Other`] becomes `{"class":NAME}`.
/// Non-finite numbers (which JSON cannot carry) are written as `null`.
pub fn encode_report(report: &Report) -> String {
    match report {
        Report::Version(v) => line("VERSION", v),
        Report::Devices(v) => line("DEVICES", v),
        Report::Device(v) => line("DEVICE", v),
        Report::Watch(v) => line("WATCH", v),
        Report::Tpv(v) => line("TPV", v),
        Report::Pps(v) => line("PPS", v),
        Report::Toff(v) => line("TOFF", v),
        Report::Error(v) => line("ERROR", v),
        Report::Other { class } => line(class, &serde_json::Map::new()),
    }
}
