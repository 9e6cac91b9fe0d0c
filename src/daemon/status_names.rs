//! The POS LV's status codes by their ICD names (`shared/reference/applanix-pos-lv.md` §4:
//! Group 1 alignment status, Group 7 time synchronisation status, Group 3 navigation solution
//! status), for the status a technician reads.

/// Group 1 alignment status.
pub fn alignment_name(code: u8) -> &'static str {
    match code {
        0 => "full navigation",
        1 => "fine align",
        2 => "aligning with GNSS (heading RMS > 15 deg)",
        3 => "aligning without GNSS (heading RMS > 15 deg)",
        4 => "aligning with GNSS (heading RMS > 45 deg)",
        5 => "aligning without GNSS (heading RMS > 45 deg)",
        6 => "coarse levelling",
        7 => "initial solution assigned",
        8 => "no valid solution",
        _ => "unknown alignment status",
    }
}

/// Group 7 time synchronisation status.
pub fn time_sync_name(code: u8) -> &'static str {
    match code {
        0 => "time not synchronised",
        1 => "time synchronising",
        2 => "time synchronised",
        3 => "time on an old offset",
        _ => "unknown time sync status",
    }
}

/// Group 3 navigation solution status (codes 9 and up differ between POS versions).
pub fn gnss_solution_name(code: i8) -> &'static str {
    match code {
        -1 => "unknown",
        0 => "no data from the receiver",
        1 => "horizontal C/A",
        2 => "3D C/A",
        3 => "horizontal DGPS",
        4 => "3D DGPS",
        5 => "float RTK",
        6 => "wide-lane RTK",
        7 => "narrow-lane RTK",
        8 => "P-code",
        _ => "version-specific solution",
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_code_has_a_name() {
        assert_eq!(alignment_name(0), "full navigation");
        assert_eq!(alignment_name(1), "fine align");
        assert_eq!(time_sync_name(2), "time synchronised");
        assert_eq!(gnss_solution_name(7), "narrow-lane RTK");
        for c in 0..=255u8 {
            assert!(!alignment_name(c).is_empty() && !time_sync_name(c).is_empty());
            assert!(!gnss_solution_name(c as i8).is_empty());
        }
    }
}
