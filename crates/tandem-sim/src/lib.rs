//! The physical scene of Tandem (`../shared/DESIGN.md` §5): a rapier world with a table, boxes,
//! a URDF arm that picks and places them, and a kinematic hand proxy.

pub mod arm;
pub mod pick;
pub mod resolve;
pub mod robot;
pub mod scene;
pub mod trajectory;
pub mod world;
