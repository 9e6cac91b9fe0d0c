//! Ray-caster benchmark (skeleton; filled by the simulator issue).
fn main() {}
