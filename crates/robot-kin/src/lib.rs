//! robot-kin (work in progress, issue 2).
