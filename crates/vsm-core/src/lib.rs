//! vsm-core: variable-stiffness elements (work in progress, issue 3).
