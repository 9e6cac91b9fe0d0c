//! (filled by the geodesy/solver issue)
