//! Remote control, as XfacePlayer and XfaceClient did it: Xface's TCP/XML protocol
//! ([`protocol`]), the paths a server may touch ([`confine`]), a client that drives a player
//! ([`client`]) — all in the core — and the player as a server (`server`, feature `net`).
//!
//! **Invariant:** only this module knows the wire format; the rest of the library sees tasks
//! as plain data.

pub mod client;
pub mod confine;
pub mod protocol;
#[cfg(feature = "net")]
pub mod server;
