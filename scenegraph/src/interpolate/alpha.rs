//! [`Alpha`]: Java3D 1.5's time-to-alpha function, reproduced to the float operation.

use crate::error::{Result, SceneGraphError};

/// Which halves of the waveform run (Java3D `INCREASING_ENABLE`, `DECREASING_ENABLE`, or both).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum AlphaMode {
    /// 0 → 1, then snap back (Java3D's default).
    #[default]
    Increasing,
    /// 1 → 0, then snap back.
    Decreasing,
    /// 0 → 1 → 0.
    IncreasingDecreasing,
}

impl AlphaMode {
    fn increasing(self) -> bool {
        matches!(self, AlphaMode::Increasing | AlphaMode::IncreasingDecreasing)
    }

    fn decreasing(self) -> bool {
        matches!(self, AlphaMode::Decreasing | AlphaMode::IncreasingDecreasing)
    }
}

/// Java3D `Alpha`: maps a time in milliseconds to a value in [0, 1].
///
/// The arithmetic is Java3D 1.5's, in the same order and precision (durations held as f32 seconds, the same `mfmod`,
/// the same ramp formulas), so a port gets the same values at the same times. Times are milliseconds on the
/// universe's clock; there is no wall clock.
///
/// ```
/// use scenegraph::interpolate::{Alpha, AlphaMode};
///
/// // Rise over 1 s, hold 0.5 s, fall over 1 s, twice, starting 2 s after the start time.
/// let a = Alpha::builder()
///     .loop_count(2)
///     .mode(AlphaMode::IncreasingDecreasing)
///     .trigger_time(2000)
///     .increasing(1000, 0)
///     .at_one(500)
///     .decreasing(1000, 0)
///     .build()
///     .unwrap();
/// assert_eq!(a.value(2000), 0.0);
/// assert_eq!(a.value(2500), 0.5);
/// assert_eq!(a.value(3200), 1.0);
/// assert_eq!(a.value(4000), 0.5);
/// assert!(!a.finished(6999) && a.finished(7001));
/// ```
#[derive(Clone, Debug, PartialEq)]
pub struct Alpha {
    loop_count: i32,
    mode: AlphaMode,
    trigger_time: f32,
    phase_delay: f32,
    increasing: f32,
    increasing_ramp_ms: i64,
    inc_ramp: f32,
    at_one: f32,
    decreasing: f32,
    decreasing_ramp_ms: i64,
    dec_ramp: f32,
    at_zero: f32,
    stop_time: f32,
    start_time: i64,
    paused: Option<i64>,
}

impl Default for Alpha {
    /// Java3D's `new Alpha()`: loop forever, increasing over 1000 ms.
    fn default() -> Self {
        Self {
            loop_count: -1,
            mode: AlphaMode::Increasing,
            trigger_time: 0.0,
            phase_delay: 0.0,
            increasing: 1.0,
            increasing_ramp_ms: 0,
            inc_ramp: 0.0,
            at_one: 0.0,
            decreasing: 0.0,
            decreasing_ramp_ms: 0,
            dec_ramp: 0.0,
            at_zero: 0.0,
            stop_time: 0.0,
            start_time: 0,
            paused: None,
        }
    }
}

/// Builds an [`Alpha`] from Java3D's parameters (milliseconds), checking them.
#[derive(Clone, Debug)]
pub struct AlphaBuilder {
    loop_count: i32,
    mode: AlphaMode,
    times: [i64; 8],
}

const TRIGGER: usize = 0;
const PHASE: usize = 1;
const INC: usize = 2;
const INC_RAMP: usize = 3;
const AT_ONE: usize = 4;
const DEC: usize = 5;
const DEC_RAMP: usize = 6;
const AT_ZERO: usize = 7;

impl AlphaBuilder {
    /// How many times to run; −1 loops forever.
    pub fn loop_count(mut self, n: i32) -> Self {
        self.loop_count = n;
        self
    }

    /// Which halves of the waveform run.
    pub fn mode(mut self, m: AlphaMode) -> Self {
        self.mode = m;
        self
    }

    /// Milliseconds after the start time at which it triggers.
    pub fn trigger_time(mut self, ms: i64) -> Self {
        self.times[TRIGGER] = ms;
        self
    }

    /// Further milliseconds to wait after the trigger.
    pub fn phase_delay(mut self, ms: i64) -> Self {
        self.times[PHASE] = ms;
        self
    }

    /// The rise from 0 to 1 and its ramp (clamped to half the duration, as Java3D does).
    pub fn increasing(mut self, duration_ms: i64, ramp_ms: i64) -> Self {
        self.times[INC] = duration_ms;
        self.times[INC_RAMP] = ramp_ms;
        self
    }

    /// How long it stays at 1.
    pub fn at_one(mut self, ms: i64) -> Self {
        self.times[AT_ONE] = ms;
        self
    }

    /// The fall from 1 to 0 and its ramp (clamped to half the duration).
    pub fn decreasing(mut self, duration_ms: i64, ramp_ms: i64) -> Self {
        self.times[DEC] = duration_ms;
        self.times[DEC_RAMP] = ramp_ms;
        self
    }

    /// How long it stays at 0.
    pub fn at_zero(mut self, ms: i64) -> Self {
        self.times[AT_ZERO] = ms;
        self
    }

    /// Checks the parameters: no negative duration, a loop count of −1 or more, and a non-zero duration for each
    /// half that runs (Java3D would divide by zero).
    pub fn build(self) -> Result<Alpha> {
        let names = [
            "trigger_time",
            "phase_delay",
            "increasing",
            "increasing ramp",
            "at_one",
            "decreasing",
            "decreasing ramp",
            "at_zero",
        ];
        for (t, name) in self.times.iter().zip(names) {
            if *t < 0 {
                return Err(SceneGraphError::InvalidParameter { name, reason: format!("negative duration {t} ms") });
            }
        }
        if self.loop_count < -1 {
            return Err(SceneGraphError::InvalidParameter {
                name: "loop_count",
                reason: format!("{} (use −1 to loop forever)", self.loop_count),
            });
        }
        if self.mode.increasing() && self.times[INC] == 0 {
            return Err(SceneGraphError::InvalidParameter { name: "increasing", reason: "zero duration".into() });
        }
        if self.mode.decreasing() && self.times[DEC] == 0 {
            return Err(SceneGraphError::InvalidParameter { name: "decreasing", reason: "zero duration".into() });
        }
        let t = self.times;
        let mut a = Alpha {
            loop_count: self.loop_count,
            mode: self.mode,
            trigger_time: t[TRIGGER] as f32 * 0.001,
            phase_delay: t[PHASE] as f32 * 0.001,
            increasing: t[INC] as f32 * 0.001,
            increasing_ramp_ms: t[INC_RAMP],
            inc_ramp: t[INC_RAMP] as f32 * 0.001,
            at_one: t[AT_ONE] as f32 * 0.001,
            decreasing: t[DEC] as f32 * 0.001,
            decreasing_ramp_ms: t[DEC_RAMP],
            dec_ramp: t[DEC_RAMP] as f32 * 0.001,
            at_zero: t[AT_ZERO] as f32 * 0.001,
            stop_time: 0.0,
            start_time: 0,
            paused: None,
        };
        if a.inc_ramp > 0.5 * a.increasing {
            a.inc_ramp = 0.5 * a.increasing;
        }
        if a.dec_ramp > 0.5 * a.decreasing {
            a.dec_ramp = 0.5 * a.decreasing;
        }
        a.compute_stop_time();
        Ok(a)
    }
}

/// Java3D's `mfmod`: a float modulo through an int cast.
fn mfmod(a: f32, b: f32) -> f32 {
    let (ta, tb) = (a.abs(), b.abs());
    let fmint = (ta / tb) as i32;
    let fm = ta - fmint as f32 * tb;
    if a < 0.0 { b - fm } else { fm }
}

/// Java3D's ramped rise over `duration` with ramp `r`, at `dt` into it.
fn ramp(dt: f32, duration: f32, r: f32) -> f32 {
    let a1 = 1.0 / (duration * r - r * r);
    if dt < r {
        0.5 * a1 * dt * dt
    } else if dt < duration - r {
        0.5 * a1 * r * r + (dt - r) * a1 * r
    } else {
        a1 * r * r + (duration - 2.0 * r) * a1 * r - 0.5 * a1 * (duration - dt) * (duration - dt)
    }
}

impl Alpha {
    /// A builder with Java3D's defaults (loop forever, increasing over 1000 ms).
    pub fn builder() -> AlphaBuilder {
        AlphaBuilder { loop_count: -1, mode: AlphaMode::Increasing, times: [0, 0, 1000, 0, 0, 0, 0, 0] }
    }

    /// Java3D's two-argument constructor `Alpha(loopCount, increasingAlphaDuration)`, with its own stop-time rule
    /// (`loopCount × increasingAlphaDuration`, set only for a non-negative loop count).
    pub fn new(loop_count: i32, increasing_ms: i64) -> Result<Alpha> {
        if increasing_ms <= 0 {
            return Err(SceneGraphError::InvalidParameter {
                name: "increasing",
                reason: format!("duration {increasing_ms} ms must be positive"),
            });
        }
        if loop_count < -1 {
            return Err(SceneGraphError::InvalidParameter { name: "loop_count", reason: format!("{loop_count}") });
        }
        let increasing = increasing_ms as f32 * 0.001;
        let mut a = Alpha { loop_count, increasing, ..Alpha::default() };
        if loop_count >= 0 {
            a.stop_time = loop_count as f32 * increasing;
        }
        Ok(a)
    }

    fn compute_stop_time(&mut self) {
        if self.loop_count >= 0 {
            let mut sum = 0.0f32;
            if self.mode.increasing() {
                sum = self.increasing + self.at_one;
            }
            if self.mode.decreasing() {
                sum += self.decreasing + self.at_zero;
            }
            self.stop_time = self.trigger_time + self.phase_delay + self.loop_count as f32 * sum;
        } else {
            self.stop_time = 0.0;
        }
    }

    /// The start time (ms): the base of all relative times.
    pub fn start_time(&self) -> i64 {
        self.start_time
    }

    /// Sets the start time (ms).
    pub fn set_start_time(&mut self, ms: i64) {
        self.start_time = ms;
    }

    /// The loop count (−1: forever).
    pub fn loop_count(&self) -> i32 {
        self.loop_count
    }

    /// The mode.
    pub fn mode(&self) -> AlphaMode {
        self.mode
    }

    /// The increasing ramp as given (Java3D returns the unclamped value).
    pub fn increasing_ramp_ms(&self) -> i64 {
        self.increasing_ramp_ms
    }

    /// The decreasing ramp as given.
    pub fn decreasing_ramp_ms(&self) -> i64 {
        self.decreasing_ramp_ms
    }

    /// Java3D `getTriggerTime()`: the stored f32 seconds × 1000, truncated, as Java3D returns it.
    pub fn trigger_time(&self) -> i64 {
        (self.trigger_time * 1000.0) as i64
    }

    /// Java3D `getPhaseDelayDuration()` (truncated like Java3D's).
    pub fn phase_delay_duration(&self) -> i64 {
        (self.phase_delay * 1000.0) as i64
    }

    /// Java3D `getIncreasingAlphaDuration()` (truncated like Java3D's).
    pub fn increasing_alpha_duration(&self) -> i64 {
        (self.increasing * 1000.0) as i64
    }

    /// Java3D `getIncreasingAlphaRampDuration()`: the ramp as given, unclamped.
    pub fn increasing_alpha_ramp_duration(&self) -> i64 {
        self.increasing_ramp_ms
    }

    /// Java3D `getAlphaAtOneDuration()` (truncated like Java3D's).
    pub fn alpha_at_one_duration(&self) -> i64 {
        (self.at_one * 1000.0) as i64
    }

    /// Java3D `getDecreasingAlphaDuration()` (truncated like Java3D's).
    pub fn decreasing_alpha_duration(&self) -> i64 {
        (self.decreasing * 1000.0) as i64
    }

    /// Java3D `getDecreasingAlphaRampDuration()`: the ramp as given, unclamped.
    pub fn decreasing_alpha_ramp_duration(&self) -> i64 {
        self.decreasing_ramp_ms
    }

    /// Java3D `getAlphaAtZeroDuration()` (truncated like Java3D's).
    pub fn alpha_at_zero_duration(&self) -> i64 {
        (self.at_zero * 1000.0) as i64
    }

    /// Java3D `getPauseTime()`: the time it was paused at, 0 when it is not paused.
    pub fn pause_time(&self) -> i64 {
        self.paused.unwrap_or(0)
    }

    fn check_duration(name: &'static str, ms: i64) -> Result<f32> {
        if ms < 0 {
            return Err(SceneGraphError::InvalidParameter { name, reason: format!("negative duration {ms} ms") });
        }
        Ok(ms as f32 * 0.001)
    }

    /// Refuses a mode whose running half would have no duration (Java3D would divide by zero).
    fn check_halves(mode: AlphaMode, increasing: f32, decreasing: f32) -> Result<()> {
        if mode.increasing() && increasing == 0.0 {
            return Err(SceneGraphError::InvalidParameter { name: "increasing", reason: "zero duration".into() });
        }
        if mode.decreasing() && decreasing == 0.0 {
            return Err(SceneGraphError::InvalidParameter { name: "decreasing", reason: "zero duration".into() });
        }
        Ok(())
    }

    /// Java3D `setLoopCount(int)` (−1: forever); the stop time follows.
    pub fn set_loop_count(&mut self, loop_count: i32) -> Result<()> {
        if loop_count < -1 {
            return Err(SceneGraphError::InvalidParameter { name: "loop_count", reason: format!("{loop_count}") });
        }
        self.loop_count = loop_count;
        self.compute_stop_time();
        Ok(())
    }

    /// Java3D `setMode(int)`; refused when the half it turns on has no duration.
    pub fn set_mode(&mut self, mode: AlphaMode) -> Result<()> {
        Self::check_halves(mode, self.increasing, self.decreasing)?;
        self.mode = mode;
        self.compute_stop_time();
        Ok(())
    }

    /// Java3D `setTriggerTime(long)`.
    pub fn set_trigger_time(&mut self, ms: i64) -> Result<()> {
        self.trigger_time = Self::check_duration("trigger_time", ms)?;
        self.compute_stop_time();
        Ok(())
    }

    /// Java3D `setPhaseDelayDuration(long)`.
    pub fn set_phase_delay_duration(&mut self, ms: i64) -> Result<()> {
        self.phase_delay = Self::check_duration("phase_delay", ms)?;
        self.compute_stop_time();
        Ok(())
    }

    /// Java3D `setIncreasingAlphaDuration(long)` (the ramp keeps its clamp, as in Java3D, until it is set again).
    pub fn set_increasing_alpha_duration(&mut self, ms: i64) -> Result<()> {
        let d = Self::check_duration("increasing", ms)?;
        Self::check_halves(self.mode, d, self.decreasing)?;
        self.increasing = d;
        self.compute_stop_time();
        Ok(())
    }

    /// Java3D `setIncreasingAlphaRampDuration(long)`: clamped to half the increasing duration.
    pub fn set_increasing_alpha_ramp_duration(&mut self, ms: i64) -> Result<()> {
        let r = Self::check_duration("increasing ramp", ms)?;
        self.increasing_ramp_ms = ms;
        self.inc_ramp = if r > 0.5 * self.increasing { 0.5 * self.increasing } else { r };
        Ok(())
    }

    /// Java3D `setAlphaAtOneDuration(long)`.
    pub fn set_alpha_at_one_duration(&mut self, ms: i64) -> Result<()> {
        self.at_one = Self::check_duration("at_one", ms)?;
        self.compute_stop_time();
        Ok(())
    }

    /// Java3D `setDecreasingAlphaDuration(long)`.
    pub fn set_decreasing_alpha_duration(&mut self, ms: i64) -> Result<()> {
        let d = Self::check_duration("decreasing", ms)?;
        Self::check_halves(self.mode, self.increasing, d)?;
        self.decreasing = d;
        self.compute_stop_time();
        Ok(())
    }

    /// Java3D `setDecreasingAlphaRampDuration(long)`: clamped to half the decreasing duration.
    pub fn set_decreasing_alpha_ramp_duration(&mut self, ms: i64) -> Result<()> {
        let r = Self::check_duration("decreasing ramp", ms)?;
        self.decreasing_ramp_ms = ms;
        self.dec_ramp = if r > 0.5 * self.decreasing { 0.5 * self.decreasing } else { r };
        Ok(())
    }

    /// Java3D `setAlphaAtZeroDuration(long)`.
    pub fn set_alpha_at_zero_duration(&mut self, ms: i64) -> Result<()> {
        self.at_zero = Self::check_duration("at_zero", ms)?;
        self.compute_stop_time();
        Ok(())
    }

    /// Freezes the alpha at `time` (Java3D `pause(long)`): later values use that time.
    pub fn pause(&mut self, time: i64) -> Result<()> {
        if time <= 0 {
            return Err(SceneGraphError::InvalidParameter {
                name: "time",
                reason: "pause time must be positive".into(),
            });
        }
        self.paused = Some(time);
        Ok(())
    }

    /// Resumes at `time` (Java3D `resume(long)`): the start time moves by the paused interval.
    pub fn resume(&mut self, time: i64) -> Result<()> {
        if time <= 0 {
            return Err(SceneGraphError::InvalidParameter {
                name: "time",
                reason: "resume time must be positive".into(),
            });
        }
        if let Some(p) = self.paused {
            let moved = i64::try_from(self.start_time as i128 + time as i128 - p as i128).map_err(|_| {
                SceneGraphError::InvalidParameter {
                    name: "time",
                    reason: format!("resuming at {time} would move the start time past the i64 range"),
                }
            })?;
            self.start_time = moved;
            self.paused = None;
        }
        Ok(())
    }

    /// Whether paused.
    pub fn is_paused(&self) -> bool {
        self.paused.is_some()
    }

    /// The value at `now` (ms), or at the pause time while paused (Java3D `value()`).
    pub fn value_now(&self, now: i64) -> f32 {
        self.value(self.paused.unwrap_or(now))
    }

    /// Java3D `finished()` at `now`: a finite loop count whose activity window has passed.
    pub fn finished(&self, now: i64) -> bool {
        let t = self.paused.unwrap_or(now);
        self.loop_count != -1 && self.since_start(t) * 0.001 > self.stop_time
    }

    /// Milliseconds from the start time to `t`, exact before the rounding to f32 (no wrap at the i64 ends).
    fn since_start(&self, t: i64) -> f32 {
        (t as i128 - self.start_time as i128) as f32
    }

    /// Java3D `value(long atTime)`.
    pub fn value(&self, at_time: i64) -> f32 {
        let t = self.since_start(at_time) * 0.001;
        let (trig, phase) = (self.trigger_time, self.phase_delay);
        let (inc, one, dec, zero) = (self.increasing, self.at_one, self.decreasing, self.at_zero);
        let finite = self.loop_count != -1;
        match self.mode {
            AlphaMode::Increasing => {
                if t <= trig + phase {
                    return 0.0;
                }
                if finite && t >= self.stop_time {
                    return 1.0;
                }
                let dt = mfmod((t - trig - phase) + 6.0 * (inc + one), inc + one);
                if self.inc_ramp == 0.0 {
                    return (dt / inc).min(1.0);
                }
                if dt >= inc {
                    return 1.0;
                }
                ramp(dt, inc, self.inc_ramp)
            }
            AlphaMode::Decreasing => {
                if t <= trig + phase {
                    return 1.0;
                }
                if finite && t >= self.stop_time {
                    return 0.0;
                }
                let dt = mfmod((t - trig - phase) + 6.0 * (dec + zero), dec + zero);
                if self.dec_ramp == 0.0 {
                    let a = dt / dec;
                    return if a > 1.0 { 0.0 } else { 1.0 - a };
                }
                if dt >= dec {
                    return 0.0;
                }
                1.0 - ramp(dt, dec, self.dec_ramp)
            }
            AlphaMode::IncreasingDecreasing => {
                if t <= trig + phase {
                    return 0.0;
                }
                if finite && t >= self.stop_time {
                    return 0.0;
                }
                let period = inc + one + dec + zero;
                let mut dt = mfmod(t - trig - phase + 6.0 * period, period);
                if self.inc_ramp == 0.0 && self.dec_ramp == 0.0 {
                    let a = dt / inc;
                    if a < 1.0 {
                        return a;
                    }
                    dt -= inc;
                    if dt < one {
                        return 1.0;
                    }
                    dt -= one;
                    let a = dt / dec;
                    return if a < 1.0 { 1.0 - a } else { 0.0 };
                }
                // Java3D's work-around for bug 4308308: a zero ramp becomes 0.00001 s here.
                let inc_r = if self.inc_ramp == 0.0 { 0.00001 } else { self.inc_ramp };
                if dt <= inc {
                    return ramp(dt, inc, inc_r);
                }
                if dt <= inc + one {
                    return 1.0;
                }
                if dt >= inc + one + dec {
                    return 0.0;
                }
                dt -= inc + one;
                let dec_r = if self.dec_ramp == 0.0 { 0.00001 } else { self.dec_ramp };
                1.0 - ramp(dt, dec, dec_r)
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn close(a: f32, b: f32) -> bool {
        (a - b).abs() < 1e-5
    }

    #[test]
    fn default_alpha_rises_over_a_second_and_snaps_back() {
        let a = Alpha::default();
        assert_eq!(a.value(0), 0.0);
        assert!(close(a.value(250), 0.25));
        assert!(close(a.value(999), 0.999));
        assert!(close(a.value(1250), 0.25), "loops");
        assert!(!a.finished(1_000_000));
    }

    #[test]
    fn every_phase_boundary_by_hand() {
        // trigger 1000, phase 500, inc 2000 (ramp 400), one 1000, dec 1000 (ramp 0), zero 500, twice.
        let a = Alpha::builder()
            .loop_count(2)
            .mode(AlphaMode::IncreasingDecreasing)
            .trigger_time(1000)
            .phase_delay(500)
            .increasing(2000, 400)
            .at_one(1000)
            .decreasing(1000, 0)
            .at_zero(500)
            .build()
            .unwrap();
        // Before trigger + phase delay: 0.
        assert_eq!(a.value(0), 0.0);
        assert_eq!(a.value(1500), 0.0);
        // Ramp: a1 = 1/(2·0.4 − 0.16) = 1/0.64. At dt = 0.2 s: 0.5·a1·0.04 = 0.03125.
        assert!(close(a.value(1700), 0.031_25));
        // End of the first ramp (dt = 0.4): 0.5·a1·0.16 = 0.125; linear part: at dt = 1.0: 0.125 + 0.6·a1·0.4 = 0.5.
        assert!(close(a.value(1900), 0.125));
        assert!(close(a.value(2500), 0.5));
        // Decelerating: dt = 1.8: a1·0.16 + 1.2·a1·0.4 − 0.5·a1·0.04 = (0.16 + 0.48 − 0.02)/0.64 = 0.96875.
        assert!(close(a.value(3300), 0.968_75));
        // At one from dt = 2 to 3 s.
        assert_eq!(a.value(3500), 1.0);
        assert_eq!(a.value(4499), 1.0);
        // Falling linearly from dt = 3 to 4 s (the decreasing ramp is 0, but ramped mode uses 0.00001 s).
        assert!((a.value(5000) - 0.5).abs() < 1e-3);
        // At zero from dt = 4 to 4.5 s, then the second loop.
        assert_eq!(a.value(5600), 0.0);
        assert!(close(a.value(6200), 0.031_25));
        // Stop time: 1 + 0.5 + 2 × 4.5 = 10.5 s → 0 after, and finished().
        assert_eq!(a.value(10_500), 0.0);
        // (10 500 ms × 0.001 rounds just above 10.5 in f32, as in Java3D, so 10 500 already counts as finished.)
        assert!(!a.finished(10_499) && a.finished(10_500));
    }

    #[test]
    fn decreasing_mode_and_finite_increasing_end_values() {
        let d = Alpha::builder().loop_count(1).mode(AlphaMode::Decreasing).decreasing(1000, 0).build().unwrap();
        assert_eq!(d.value(0), 1.0);
        assert!(close(d.value(250), 0.75));
        assert_eq!(d.value(1000), 0.0);
        assert_eq!(d.value(5000), 0.0);
        let i = Alpha::builder().loop_count(3).increasing(1000, 0).at_one(1000).build().unwrap();
        assert_eq!(i.value(1500), 1.0);
        assert!(close(i.value(2500), 0.5));
        assert_eq!(i.value(6000), 1.0, "finished increasing alphas end at 1");
        // Ramps are clamped to half the duration.
        let r = Alpha::builder().increasing(1000, 900).build().unwrap();
        assert_eq!(r.increasing_ramp_ms(), 900);
        assert!(close(r.value(500), 0.5));
    }

    #[test]
    fn two_argument_constructor_pause_resume_and_errors() {
        let a = Alpha::new(2, 500).unwrap();
        assert!(!a.finished(1000) && a.finished(1001));
        assert_eq!(a.value(1000), 1.0);
        let mut p = Alpha::default();
        p.pause(300).unwrap();
        assert!(close(p.value_now(900), 0.3));
        p.resume(900).unwrap();
        assert_eq!(p.start_time(), 600);
        assert!(close(p.value_now(900), 0.3));
        assert!(Alpha::builder().increasing(-1, 0).build().is_err());
        assert!(Alpha::builder().at_one(-5).build().is_err());
        assert!(Alpha::builder().mode(AlphaMode::Decreasing).build().is_err(), "zero decreasing duration");
        assert!(Alpha::new(1, 0).is_err());
        assert!(p.pause(0).is_err());
    }
}
