//! One TCP connection: socket2 set-up, framed writes, and reads that give up at a deadline.

use crate::frame::{Frame, FrameDecoder, FrameIssue};
use socket2::{Domain, Protocol, SockAddr, Socket, TcpKeepalive, Type};
use std::io::{self, Read, Write};
use std::net::{Shutdown, TcpStream, ToSocketAddrs};
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

/// How often a blocked read wakes up to look at the stop flag.
const POLL: Duration = Duration::from_millis(50);

/// What a read produced.
pub(crate) enum Received {
    /// A complete frame.
    Frame(Frame),
    /// Damage in the stream.
    Issue(FrameIssue),
    /// Nothing before the deadline.
    Timeout,
    /// The stop flag was raised.
    Stopped,
}

/// Connects with a timeout, TCP_NODELAY and keepalive.
pub(crate) fn connect(
    address: &str,
    timeout: Duration,
    keepalive: Duration,
) -> io::Result<TcpStream> {
    let mut last = io::Error::new(
        io::ErrorKind::NotFound,
        format!("{address} resolves to no address"),
    );
    for addr in address.to_socket_addrs()? {
        let socket = Socket::new(Domain::for_address(addr), Type::STREAM, Some(Protocol::TCP))?;
        match socket.connect_timeout(&SockAddr::from(addr), timeout) {
            Ok(()) => {
                socket.set_tcp_nodelay(true)?;
                socket.set_keepalive(true)?;
                let ka = TcpKeepalive::new()
                    .with_time(keepalive)
                    .with_interval(keepalive);
                #[cfg(any(target_os = "linux", target_os = "android"))]
                let ka = ka.with_retries(3);
                socket.set_tcp_keepalive(&ka)?;
                return Ok(socket.into());
            }
            Err(e) => last = e,
        }
    }
    Err(last)
}

/// A connected device: the stream and its frame decoder.
pub(crate) struct Link {
    stream: TcpStream,
    decoder: FrameDecoder,
    buf: Vec<u8>,
}

impl Link {
    pub(crate) fn new(stream: TcpStream) -> Self {
        Link {
            stream,
            decoder: FrameDecoder::new(),
            buf: vec![0; 64 * 1024],
        }
    }

    pub(crate) fn send(&mut self, bytes: &[u8]) -> io::Result<()> {
        self.stream.write_all(bytes)?;
        self.stream.flush()
    }

    pub(crate) fn decoder(&self) -> &FrameDecoder {
        &self.decoder
    }

    /// The next frame or issue, waiting at most until `deadline`.
    pub(crate) fn recv(&mut self, deadline: Instant, stop: &AtomicBool) -> io::Result<Received> {
        loop {
            if let Some(item) = self.decoder.next_frame() {
                return Ok(match item {
                    Ok(f) => Received::Frame(f),
                    Err(i) => Received::Issue(i),
                });
            }
            if stop.load(Ordering::Relaxed) {
                return Ok(Received::Stopped);
            }
            let now = Instant::now();
            if now >= deadline {
                return Ok(Received::Timeout);
            }
            // With a frame held for lookahead, wait only briefly before telling the decoder the line is idle.
            let poll = if self.decoder.pending() > 0 {
                Duration::from_millis(2)
            } else {
                POLL
            };
            self.stream
                .set_read_timeout(Some((deadline - now).clamp(Duration::from_millis(1), poll)))?;
            match self.stream.read(&mut self.buf) {
                Ok(0) => {
                    return Err(io::Error::new(
                        io::ErrorKind::UnexpectedEof,
                        "device closed the connection",
                    ));
                }
                Ok(n) => self.decoder.push(&self.buf[..n]),
                Err(e)
                    if matches!(
                        e.kind(),
                        io::ErrorKind::WouldBlock
                            | io::ErrorKind::TimedOut
                            | io::ErrorKind::Interrupted
                    ) =>
                {
                    self.decoder.settle()
                }
                Err(e) => return Err(e),
            }
        }
    }

    pub(crate) fn close(&mut self) {
        let _ = self.stream.shutdown(Shutdown::Both);
    }
}
