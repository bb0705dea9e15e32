//! The physical scene of Tandem ([the design document](../tandem_cosim/design/index.html), §6): a rapier world with a table, boxes,
//! URDF arms that pick and place them (several sharing it without meeting, [`clearance`]), and a kinematic hand
//! proxy.

pub mod arm;
pub mod body;
pub mod capsule;
pub mod clearance;
pub mod drive;
pub mod hull;
pub mod ik;
pub mod joint;
mod lump;
pub mod pick;
pub mod resolve;
pub mod robot;
pub mod scene;
pub mod separation;
pub mod stopping;
pub mod trajectory;
pub mod world;
