//! Input paced to the frames: at a low frame rate a click's press, its release and the moves after it all arrive
//! between two frames, and egui, which looks at the pointer once a frame, then sees no button held on the slider
//! that was clicked (the value does not move) or sees the press where the pointer went next. The pacer holds events
//! back so that each frame sees at most one button change, and a button change without the moves after it (nor,
//! for a release, the moves before it): the rest go on after the next frame, in order.

use std::collections::VecDeque;

/// What an event is to the pacer.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Pace {
    /// A mouse button went down.
    Press,
    /// A mouse button went up.
    Release,
    /// The cursor moved.
    Move,
    /// Any other input (keys, the wheel): it keeps its place in the order.
    Other,
}

/// Holds input events back to the next frame where one frame would see too much of them.
#[derive(Debug)]
pub(crate) struct InputPacer<T> {
    queue: VecDeque<(Pace, T)>,
    pressed: bool,
    released: bool,
    moved: bool,
}

impl<T> Default for InputPacer<T> {
    fn default() -> Self {
        Self { queue: VecDeque::new(), pressed: false, released: false, moved: false }
    }
}

impl<T> InputPacer<T> {
    /// Takes an event: returns it when it may go to this frame, or keeps it for a later one.
    pub(crate) fn offer(&mut self, pace: Pace, event: T) -> Option<T> {
        if self.queue.is_empty() && !self.must_wait(pace) {
            self.note(pace);
            Some(event)
        } else {
            self.queue.push_back((pace, event));
            None
        }
    }

    /// A frame was drawn: the events held back that may go to the next one, in order.
    pub(crate) fn frame_done(&mut self) -> Vec<T> {
        (self.pressed, self.released, self.moved) = (false, false, false);
        let mut out = Vec::new();
        while let Some((pace, _)) = self.queue.front() {
            if self.must_wait(*pace) {
                break;
            }
            let (pace, event) = self.queue.pop_front().expect("a front");
            self.note(pace);
            out.push(event);
        }
        out
    }

    /// Whether events are held back (the window then asks for another frame).
    pub(crate) fn is_holding(&self) -> bool {
        !self.queue.is_empty()
    }

    fn must_wait(&self, pace: Pace) -> bool {
        match pace {
            Pace::Press => self.pressed || self.released,
            Pace::Release => self.pressed || self.moved,
            Pace::Move => self.pressed || self.released,
            Pace::Other => false,
        }
    }

    fn note(&mut self, pace: Pace) {
        match pace {
            Pace::Press => self.pressed = true,
            Pace::Release => self.released = true,
            Pace::Move => self.moved = true,
            Pace::Other => {}
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Feeds `events` between two frames, then frames until nothing is held; returns what each frame saw.
    fn frames(events: &[(Pace, &'static str)]) -> Vec<Vec<&'static str>> {
        let mut p = InputPacer::default();
        let mut seen = vec![events.iter().filter_map(|&(k, e)| p.offer(k, e)).collect::<Vec<_>>()];
        while p.is_holding() {
            seen.push(p.frame_done());
        }
        seen
    }

    #[test]
    fn a_click_at_one_frame_a_second_is_a_press_then_a_release() {
        use Pace::*;
        // Move onto the rail, click, move away: all between two frames at 1 fps.
        let seen = frames(&[(Move, "to rail"), (Press, "down"), (Release, "up"), (Move, "away")]);
        assert_eq!(seen, vec![vec!["to rail", "down"], vec!["up"], vec!["away"]]);
    }

    #[test]
    fn a_drag_ends_a_frame_after_its_last_move() {
        use Pace::*;
        let seen = frames(&[(Press, "down"), (Move, "m1"), (Move, "m2"), (Release, "up")]);
        assert_eq!(seen, vec![vec!["down"], vec!["m1", "m2"], vec!["up"]]);
    }

    #[test]
    fn at_a_high_frame_rate_nothing_waits_and_the_order_is_kept() {
        use Pace::*;
        let mut p = InputPacer::default();
        assert_eq!(p.offer(Move, 1), Some(1));
        assert_eq!(p.offer(Press, 2), Some(2));
        assert!(p.frame_done().is_empty());
        assert_eq!(p.offer(Release, 3), Some(3));
        assert_eq!(p.offer(Other, 4), Some(4));
        assert!(p.frame_done().is_empty());
        // A double click between two frames: each change gets its frame; a key behind them keeps its place.
        let seen = frames(&[(Press, "d1"), (Release, "u1"), (Press, "d2"), (Other, "key"), (Release, "u2")]);
        assert_eq!(seen, vec![vec!["d1"], vec!["u1"], vec!["d2", "key"], vec!["u2"]]);
    }
}
