//! The physical scene of Tandem ([the design document](../tandem_cosim/design/index.html), §6): a rapier world with a table, boxes,
//! a URDF arm that picks and places them, and a kinematic hand proxy.

pub mod arm;
pub mod drive;
pub mod pick;
pub mod resolve;
pub mod robot;
pub mod scene;
pub mod trajectory;
pub mod world;
