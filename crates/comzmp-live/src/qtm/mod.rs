//! Input from Qualisys Track Manager's real-time server (`--source qtm:HOST[:PORT]`): the
//! protocol's packets ([`packet`]), the parameters' names ([`params`]), the client that turns
//! frames into live samples ([`client`]), and a stand-in server for the tests and the benchmark
//! ([`fake`]).

pub mod client;
pub mod fake;
pub mod packet;
pub mod params;

#[cfg(test)]
mod tests;
