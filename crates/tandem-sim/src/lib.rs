//! The physical scene of Tandem (`../shared/DESIGN.md` §5).

pub mod resolve;
pub mod robot;
