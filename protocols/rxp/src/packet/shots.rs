//! Unpacked shot and echo packets (one shot or one echo per packet).
//!
//! Angles are raw LSB of `units.line_circle_count` / `units.frame_circle_count` per revolution;
//! `systime` is raw LSB of `units.time_unit` (32-bit) or `units.time_unit_hi_prec` (`_hr`).

use crate::id::PacketId;
use crate::packet::field::fixed_packet;

fixed_packet! {
    /// `laser_shot` 10/0.
    LaserShot = PacketId::LASER_SHOT, bits = 32;
    /// Internal time of the shot, LSB of `time_unit`.
    systime: u32 = 0, 32;
}

fixed_packet! {
    /// `laser_shot_1angle` 10/1.
    LaserShot1Angle = PacketId::LASER_SHOT_1ANGLE, bits = 64;
    /// Internal time of the shot, LSB of `time_unit`.
    systime: u32 = 0, 32;
    /// Line angle, LSB of `line_circle_count`.
    line_angle: u32 = 32, 32;
}

fixed_packet! {
    /// `laser_shot_2angles` 10/2: the plain shot form a simulator writes.
    LaserShot2Angles = PacketId::LASER_SHOT_2ANGLES, bits = 96;
    /// Internal time of the shot, LSB of `time_unit`.
    systime: u32 = 0, 32;
    /// Line angle, LSB of `line_circle_count`.
    line_angle: u32 = 32, 32;
    /// Frame angle, LSB of `frame_circle_count`.
    frame_angle: u32 = 64, 32;
}

fixed_packet! {
    /// `laser_shot_2angles_rad` 20/0.
    LaserShot2AnglesRad = PacketId::LASER_SHOT_2ANGLES_RAD, bits = 112;
    /// Internal time of the shot, LSB of `time_unit`.
    systime: u32 = 0, 32;
    /// Line angle, LSB of `line_circle_count`.
    line_angle: u32 = 32, 32;
    /// Frame angle, LSB of `frame_circle_count`.
    frame_angle: u32 = 64, 32;
    /// Background radiation, raw.
    backgnd_rad: u16 = 96, 16;
}

fixed_packet! {
    /// `laser_shot_2angles_hr` 67/0.
    LaserShot2AnglesHr = PacketId::LASER_SHOT_2ANGLES_HR, bits = 128;
    /// Internal time of the shot, LSB of `time_unit_hi_prec` (64-bit counter).
    systime: u64 = 0, 64;
    /// Line angle (24 bits), LSB of `line_circle_count`.
    line_angle: u32 = 72, 24;
    /// Frame angle, LSB of `frame_circle_count`.
    frame_angle: u32 = 96, 32;
}

fixed_packet! {
    /// `echo` 42/0: one echo of the preceding shot (the plain echo form a simulator writes).
    EchoPacket = PacketId::ECHO, bits = 96;
    /// Range, LSB of `range_unit`.
    range: i32 = 0, 32;
    /// Amplitude, LSB of `amplitude_unit`.
    ampl: u16 = 32, 16;
    /// Raw reflectance field, LSB of `amplitude_unit` (not RiVLib's calibrated reflectance).
    refl: i16 = 48, 16;
    /// Echo flags (bit meanings in packets not public).
    flags: u16 = 64, 16;
    /// Pulse-shape deviation.
    dev: i16 = 80, 16;
}

fixed_packet! {
    /// `laser_echo` 11/0 (older echo form).
    LaserEcho = PacketId::LASER_ECHO, bits = 48;
    /// Range, LSB of `range_unit`.
    range: i32 = 0, 32;
    /// Amplitude, LSB of `amplitude_unit`.
    amplitude: u16 = 32, 16;
}

fixed_packet! {
    /// `laser_echo_qual` 11/1 (older echo form with quality).
    LaserEchoQual = PacketId::LASER_ECHO_QUAL, bits = 64;
    /// Range, LSB of `range_unit`.
    range: i32 = 0, 32;
    /// Amplitude, LSB of `amplitude_unit`.
    amplitude: u16 = 32, 16;
    /// Flags.
    flags: u8 = 48, 8;
    /// Quality.
    quality: u8 = 56, 8;
}
