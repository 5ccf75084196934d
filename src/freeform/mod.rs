//! Free-form holders: shells grown on the object's surface until they hold it by form closure.

pub mod bvh;
pub(crate) mod refine;
pub mod snapfit;
pub mod split;
pub mod thicken;
pub mod verify;
