//! The volume-fraction ↔ diameter map (paper §3.3), measured exactly instead of fitted.
//! (Filled in below.)
