//! The subcommands of the `morphwing` binary, one module each, and the
//! argument types they share.

mod aircraft;
mod args;
mod examples;
mod mission;
mod profiles;
mod serve;
mod sim;
mod stability;
mod trim;
mod trim_space;
mod turbulence;

pub(crate) use aircraft::*;
pub(crate) use args::*;
pub(crate) use examples::*;
pub(crate) use mission::*;
pub(crate) use profiles::*;
pub(crate) use serve::*;
pub(crate) use sim::*;
pub(crate) use stability::*;
pub(crate) use trim::*;
pub(crate) use trim_space::*;
pub(crate) use turbulence::*;
