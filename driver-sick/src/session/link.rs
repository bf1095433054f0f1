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
    /// How the stream ended, once it has: returned after the frames before it.
    ended: Option<io::Error>,
}

impl Link {
    pub(crate) fn new(stream: TcpStream) -> Self {
        Link {
            stream,
            decoder: FrameDecoder::new(),
            buf: vec![0; 64 * 1024],
            ended: None,
        }
    }

    pub(crate) fn send(&mut self, bytes: &[u8]) -> io::Result<()> {
        self.stream.write_all(bytes)?;
        self.stream.flush()
    }

    pub(crate) fn decoder(&self) -> &FrameDecoder {
        &self.decoder
    }

    /// The next frame or issue, waiting at most until `deadline`. When the stream ends, every
    /// frame that came before the end is returned first (a frame held for lookahead, waiting to see
    /// whether its last bytes begin another, is decided then), and the error after them.
    pub(crate) fn recv(&mut self, deadline: Instant, stop: &AtomicBool) -> io::Result<Received> {
        loop {
            if let Some(item) = self.decoder.next_frame() {
                return Ok(match item {
                    Ok(f) => Received::Frame(f),
                    Err(i) => Received::Issue(i),
                });
            }
            if let Some(e) = self.ended.take() {
                // Once more if called again: the stream stays ended.
                self.ended = Some(io::Error::new(e.kind(), e.to_string()));
                return Err(e);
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
                Ok(0) => self.end(io::Error::new(
                    io::ErrorKind::UnexpectedEof,
                    "device closed the connection",
                )),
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
                Err(e) => self.end(e),
            }
        }
    }

    /// No more bytes will come: what is buffered is decided now, the error after it.
    fn end(&mut self, e: io::Error) {
        self.decoder.finish();
        self.ended = Some(e);
    }

    pub(crate) fn close(&mut self) {
        let _ = self.stream.shutdown(Shutdown::Both);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::frame::encode_cola_b;
    use std::net::TcpListener;

    /// A device that sends `bytes` and closes the connection before the client reads anything.
    fn device_that_sends_and_closes(bytes: Vec<u8>) -> TcpStream {
        let listener = TcpListener::bind("127.0.0.1:0").unwrap();
        let addr = listener.local_addr().unwrap();
        let device = std::thread::spawn(move || {
            let (mut s, _) = listener.accept().unwrap();
            s.write_all(&bytes).unwrap();
            s.shutdown(Shutdown::Both).unwrap();
        });
        let client = TcpStream::connect(addr).unwrap();
        device.join().unwrap();
        client
    }

    fn recv_all(link: &mut Link) -> (Vec<Vec<u8>>, Vec<FrameIssue>, io::Error) {
        let stop = AtomicBool::new(false);
        let deadline = Instant::now() + Duration::from_secs(20);
        let (mut frames, mut issues) = (Vec::new(), Vec::new());
        loop {
            match link.recv(deadline, &stop) {
                Ok(Received::Frame(f)) => frames.push(f.payload),
                Ok(Received::Issue(i)) => issues.push(i),
                Ok(Received::Timeout | Received::Stopped) => panic!("no end of stream"),
                Err(e) => return (frames, issues, e),
            }
        }
    }

    #[test]
    fn a_frame_held_for_lookahead_is_delivered_when_the_device_closes() {
        // Regression (found by the 8-hour soak: 1 scan in ~1000 closes): a frame whose last bytes
        // could begin a header waits for the next read or an idle poll; when the next read was the
        // end of the stream, the frame was dropped with the connection.
        // A payload ending 02 02 02 whose checksum is 02: the frame ends in what could be a magic.
        let mut payload = b"sSN LMDscandata ".to_vec();
        payload.push(payload.iter().fold(0, |a, &b| a ^ b));
        payload.extend_from_slice(&[2, 2, 2]);
        let held = encode_cola_b(&payload);
        assert_eq!(held[held.len() - 4..], [2, 2, 2, 2]);
        let mut wire = encode_cola_b(b"sRA FirmwareVersion \x00\x01V");
        wire.extend_from_slice(&held);
        let mut link = Link::new(device_that_sends_and_closes(wire));
        let (frames, issues, e) = recv_all(&mut link);
        assert_eq!(frames, [b"sRA FirmwareVersion \x00\x01V".to_vec(), payload]);
        assert!(issues.is_empty(), "{issues:?}");
        assert_eq!(e.kind(), io::ErrorKind::UnexpectedEof);
        assert_eq!(e.to_string(), "device closed the connection");
    }

    #[test]
    fn a_frame_cut_by_the_close_is_reported_truncated() {
        let whole = encode_cola_b(b"sRA A \x01");
        let mut wire = whole.clone();
        wire.extend_from_slice(&encode_cola_b(b"sSN LMDscandata 123456")[..12]);
        let mut link = Link::new(device_that_sends_and_closes(wire));
        let (frames, issues, e) = recv_all(&mut link);
        assert_eq!(frames, [b"sRA A \x01".to_vec()]);
        assert_eq!(
            issues,
            [FrameIssue::Truncated {
                offset: whole.len() as u64,
                length: 12
            }]
        );
        assert_eq!(e.kind(), io::ErrorKind::UnexpectedEof);
    }
}
