//! Remote control, as XfacePlayer and XfaceClient did it: Xface's TCP/XML protocol
//! ([`protocol`]), the paths a server may touch ([`confine`]), the player as a server
//! ([`server`]) and a client that drives one ([`client`]).
//!
//! **Invariant:** only this module knows the wire format; the rest of the library sees tasks
//! as plain data.

pub mod client;
pub mod confine;
pub mod protocol;
pub mod server;
