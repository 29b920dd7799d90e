//! linarm-ctl: the LINarm controller (work in progress, issue 5).
