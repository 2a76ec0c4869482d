//! # uwml_core
//!
//! The `no_std`, allocation-free core of uwml: the kinematics and dynamics of the 3-joint
//! underwater mechanical leg (UWML), its underwater disturbances, the extended state observer and
//! the sliding-mode controllers of the paper "Adaptive Super-Twisting Sliding Mode Control of
//! Underwater Mechanical Leg with Extended State Observer" (Actuators 2023), stepped at a fixed
//! period. Equation numbers `(n)` are the paper's; the conventions are in docs/conventions.md.
//!
//! Units are SI throughout (m, rad, s, kg, N·m). Joint vectors are `[f64; 3]` in the order
//! hip yaw, hip pitch, knee pitch; matrices are row-major `[[f64; 3]; 3]`.
#![no_std]
#![forbid(unsafe_code)]
#![deny(missing_docs)]

pub mod control;
pub mod drivetrain;
pub mod dynamics;
pub mod error;
pub mod leg;
pub mod math;
pub mod stats;
pub mod traj;
pub mod underwater;
