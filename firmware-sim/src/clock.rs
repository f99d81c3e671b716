//! [`Clock`]: the time base of the loop, and [`SimClock`], a clock the test sets by hand.

/// Time as the firmware sees it.
///
/// `now_us` schedules (ticks, lateness, staleness); `cycles` measures the cost of one solve,
/// sent in `Estimate.solve_cycles` and checked against
/// [`LoopConfig::deadline_cycles`](crate::LoopConfig::deadline_cycles). The two may be unrelated: a host run in simulated
/// time advances `now_us` by one period per tick while `cycles` counts real nanoseconds.
pub trait Clock {
    /// Monotonic time in microseconds.
    fn now_us(&mut self) -> u64;
    /// A free-running cycle counter; differences are taken with wrapping arithmetic.
    fn cycles(&mut self) -> u32;
}

/// A clock that only moves when told: `now_us` is set by the test or simulator, `cycles`
/// advances by [`cycles_per_read`](Self::cycles_per_read) at each read, so one solve (two
/// reads) costs exactly that many cycles.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct SimClock {
    /// Current time in microseconds.
    pub now_us: u64,
    /// The cycle counter.
    pub cycle_count: u32,
    /// Cycles added at each [`Clock::cycles`] read (the simulated cost of one solve).
    pub cycles_per_read: u32,
}

impl SimClock {
    /// A clock at time 0 whose solves cost `cycles_per_solve` cycles.
    pub const fn new(cycles_per_solve: u32) -> Self {
        Self {
            now_us: 0,
            cycle_count: 0,
            cycles_per_read: cycles_per_solve,
        }
    }

    /// Moves time forward by `dt_us` microseconds.
    pub fn advance_us(&mut self, dt_us: u64) {
        self.now_us = self.now_us.saturating_add(dt_us);
    }
}

impl Clock for SimClock {
    fn now_us(&mut self) -> u64 {
        self.now_us
    }

    fn cycles(&mut self) -> u32 {
        let now = self.cycle_count;
        self.cycle_count = self.cycle_count.wrapping_add(self.cycles_per_read);
        now
    }
}

impl<T: Clock + ?Sized> Clock for &mut T {
    fn now_us(&mut self) -> u64 {
        (**self).now_us()
    }

    fn cycles(&mut self) -> u32 {
        (**self).cycles()
    }
}
