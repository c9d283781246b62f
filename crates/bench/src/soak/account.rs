//! The soak's sample accounting: which slot a sequence number the monitor
//! reports belongs to, and how many samples were sent and received while a
//! monitor watched.
//!
//! Feeds whose sequence restarted at 0 reuse sequence numbers, so a number
//! alone names several slots, one per such feed; the feed that sent it is
//! the newest one whose slots include it. A feed that is still running may
//! have sent one slot more than its `DONE` counter says (it stores that
//! after the send, and may be stopped in between), so the slots a live
//! feed may have sent end at its `IN_FLIGHT` counter; a number beyond
//! `DONE` looked up against `DONE` would fall to an older feed's slots,
//! seconds or minutes earlier.

/// The slots one feed process sent or may have sent: `first..end`, with
/// seq = slot - offset.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Span {
    pub first: u64,
    pub end: u64,
    pub offset: u64,
}

/// The slot of sequence number `seq`: that of the newest feed (`spans` in
/// the order the feeds started) whose slots include it.
pub fn slot_of(spans: &[Span], seq: u64) -> Option<u64> {
    spans.iter().rev().find_map(|s| {
        let slot = seq.checked_add(s.offset)?;
        (s.first..s.end).contains(&slot).then_some(slot)
    })
}

/// A monitor process as its statuses showed it: the slot of the last
/// sample and the samples received, at its first and its last status.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Watched {
    pub first_slot: u64,
    pub first_received: u64,
    pub last_slot: u64,
    pub last_received: u64,
}

/// What one monitor process watched: the samples the feeds sent after its
/// first status's last sample up to its last status's, and those it
/// received in between.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct Observed {
    pub sent: u64,
    pub received: u64,
}

impl Observed {
    /// Samples sent in the span and not received: lost between feed and
    /// monitor. Negative only if the slots were placed wrongly (a bug of
    /// the soak).
    pub fn lost(&self) -> i64 {
        self.sent as i64 - self.received as i64
    }
}

/// What monitor `w` watched, against the feeds' sent slots `sent` (each
/// span's `end` the slot after its last sent sample).
pub fn observed(w: &Watched, sent: &[Span]) -> Observed {
    let from = w.first_slot + 1;
    let to = w.last_slot + 1;
    Observed {
        sent: sent
            .iter()
            .map(|s| s.end.min(to).saturating_sub(s.first.max(from)))
            .sum(),
        received: w.last_received.saturating_sub(w.first_received),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Feed 0 from slot 0 (seq = slot), feed 1 restarting its sequence at
    /// slot 1_200, feed 2 continuing feed 1's, feed 3 restarting again.
    fn spans() -> Vec<Span> {
        vec![
            Span {
                first: 0,
                end: 1_000,
                offset: 0,
            },
            Span {
                first: 1_200,
                end: 2_000,
                offset: 1_200,
            },
            Span {
                first: 2_300,
                end: 3_000,
                offset: 1_200,
            },
            Span {
                first: 3_100,
                end: 3_500,
                offset: 3_100,
            },
        ]
    }

    #[test]
    fn a_reused_sequence_number_belongs_to_the_newest_feed_that_sent_it() {
        let s = spans();
        // seq 100: sent by feeds 0 (slot 100), 1 (1_300) and 3 (3_200).
        assert_eq!(slot_of(&s, 100), Some(3_200));
        assert_eq!(slot_of(&s[..3], 100), Some(1_300));
        // Feed 2 continues feed 1's sequence: seq 1_200 is slot 2_400.
        assert_eq!(slot_of(&s, 1_200), Some(2_400));
        // Feed 3 sent 400 slots: seq 450 is an older feed's.
        assert_eq!(slot_of(&s, 450), Some(1_650));
        assert_eq!(slot_of(&s, 950), Some(950));
        // In no feed's slots (1_000..1_200: the publisher was down).
        assert_eq!(slot_of(&s, 1_900), None);
    }

    /// The case that made the soak count more received than sent: a live
    /// feed stopped between a send and its DONE counter. Against DONE the
    /// last sample would fall to feed 1's slots, 1_900 slots too early.
    #[test]
    fn the_sample_a_stopped_feed_was_sending_is_its_own() {
        let mut s = spans();
        let seq = 3_499 - 3_100;
        s[3].end = 3_499; // DONE
        assert_eq!(slot_of(&s, seq), Some(seq + 1_200));
        s[3].end = 3_500; // IN_FLIGHT
        assert_eq!(slot_of(&s, seq), Some(3_499));
    }

    #[test]
    fn a_monitor_watching_across_feeds_counts_their_slots_only() {
        let s = spans();
        // First status at slot 899, last at 2_399: the feeds sent
        // 900..1_000, 1_200..2_000 and 2_300..2_400.
        let w = Watched {
            first_slot: 899,
            first_received: 5_000,
            last_slot: 2_399,
            last_received: 5_990,
        };
        let o = observed(&w, &s);
        assert_eq!(o.sent, 100 + 800 + 100);
        assert_eq!(o.received, 990);
        assert_eq!(o.lost(), 10);
        // A monitor that saw one status only watched nothing.
        let one = Watched {
            first_slot: 3_200,
            first_received: 7,
            last_slot: 3_200,
            last_received: 7,
        };
        assert_eq!(observed(&one, &s), Observed::default());
    }

    /// Statuses placed by their sequence numbers: a monitor watching while
    /// feeds restart (their sequences going back to 0) counts exactly
    /// what it was sent.
    #[test]
    fn statuses_placed_by_sequence_number_account_exactly() {
        let s = spans();
        // A monitor that received everything from feed 1's seq 100 (its
        // first status, while feed 1 ran) to feed 3's seq 50 (its last).
        let first = slot_of(&s[..2], 100).unwrap();
        let last = slot_of(&s, 50).unwrap();
        assert_eq!((first, last), (1_300, 3_150));
        let sent_between = (2_000 - 1_301) + (3_000 - 2_300) + (3_151 - 3_100);
        let w = Watched {
            first_slot: first,
            first_received: 100,
            last_slot: last,
            last_received: 100 + sent_between,
        };
        assert_eq!(observed(&w, &s).lost(), 0);
    }
}
