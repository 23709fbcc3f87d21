//! The hoop truss on the host: kinematics and dynamics in reduced coordinates (one angle
//! per cell), the drive (torsional springs, motor, pulley friction) and the locks.

pub mod drive;
pub mod dynamics;
pub mod kinematics;
