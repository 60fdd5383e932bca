//! legspring live: each hop's leg-spring numbers while the subject hops, from Qualisys QTM's
//! real-time stream (docs/method.md §11).
//!
//! [`client`] speaks the protocol ([`protocol`], [`params`]) to QTM or to [`server`], which
//! plays a recording through the same protocol (`--replay`, and the tests' mock QTM).
//! [`session`] calibrates on the first quiet standing and analyses each hop as it ends with
//! the offline code ([`estimate::analysis::analyse_last_hop`]); [`record`] writes what was seen
//! as a QTM export that `legspring run` reads.

pub mod client;
pub mod params;
pub mod protocol;
pub mod record;
pub mod server;
pub mod session;
pub mod stream;

use std::path::PathBuf;

/// What can go wrong live.
#[derive(Debug, thiserror::Error)]
pub enum LiveError {
    /// The connection failed.
    #[error("connection: {0}")]
    Io(#[from] std::io::Error),
    /// A packet broke the protocol.
    #[error("QTM stream: {0}")]
    Protocol(protocol::ProtocolError),
    /// The parameters could not be read.
    #[error("QTM stream: {0}")]
    Params(#[from] params::ParamsError),
    /// No connection could be made.
    #[error("cannot connect to {addr}: {reason}")]
    Connect {
        /// Where.
        addr: String,
        /// Why.
        reason: String,
    },
    /// The server refused or answered something else.
    #[error("QTM answered {what} with {said}")]
    Refused {
        /// To what.
        what: String,
        /// What it said.
        said: String,
    },
    /// The connection was lost for good.
    #[error("lost the stream from {addr}: {reason}")]
    Lost {
        /// Where.
        addr: String,
        /// Why.
        reason: String,
    },
    /// The stream or the replayed file cannot be analysed live.
    #[error("{what}: {reason}")]
    Input {
        /// Which stream or file.
        what: String,
        /// Why.
        reason: String,
    },
    /// Reading or calibrating failed.
    #[error(transparent)]
    Ingest(#[from] ingest::IngestError),
    /// A file could not be written.
    #[error("{}: {source}", path.display())]
    Write {
        /// Which.
        path: PathBuf,
        /// Why.
        source: std::io::Error,
    },
    /// Writing a CSV row failed.
    #[error("{}: {source}", path.display())]
    Csv {
        /// Which.
        path: PathBuf,
        /// Why.
        source: csv::Error,
    },
}

impl From<protocol::ProtocolError> for LiveError {
    fn from(e: protocol::ProtocolError) -> Self {
        match e {
            protocol::ProtocolError::Io(io) => LiveError::Io(io),
            other => LiveError::Protocol(other),
        }
    }
}
