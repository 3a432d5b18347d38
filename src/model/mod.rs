//! burn modules of the appendix (in progress).
