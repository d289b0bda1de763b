//! Tests of the readers and writers on files written by hand.

mod common;
mod formats;
mod malformed;
mod output;
mod roundtrip;
