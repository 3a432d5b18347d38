//! HARI — Human-Assisted Reinforced Interaction (Nguyen, Bisk, Daumé III; ICML 2022).
//!
//! `framework` is the paper's §2–§4 generic over any POMDP; `han` is the human-assisted navigation
//! problem of §5 that hosts it; `agents` holds the agents of Table 1, learned and rule-based;
//! `play` puts a person in the loop.

pub mod agents;
pub mod atomic;
pub mod cli;
pub mod config;
pub mod eval;
pub mod experiment;
pub mod framework;
pub mod han;
pub mod model;
pub mod play;
pub mod plot;
pub mod probe;
pub mod streams;
pub mod train;
