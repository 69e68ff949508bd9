//! Watching the program think: a [`Simulator`] wrapper that records the imagined trajectory
//! of the first few rollouts of a decision, for viewers. It changes no draw and no outcome.

use crate::sampling::FastRng;
use crate::{Contact, Simulator};
use serde::Serialize;
use std::sync::Mutex;
use std::sync::atomic::{AtomicUsize, Ordering};

/// One imagined plan as it played out.
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct Trajectory {
    /// The plan's first action.
    pub first_action: usize,
    /// The bird's imagined y after each step (index 0 = after the first action).
    pub ys: Vec<f32>,
    /// True if the plan collided (its last y is where).
    pub crashed: bool,
}

/// Records up to `limit` rollouts of `inner`.
pub struct Recorder<'a, S: Simulator> {
    inner: &'a S,
    y_of: fn(&S::State) -> f64,
    next: AtomicUsize,
    slots: Vec<Mutex<Trajectory>>,
}

impl<'a, S: Simulator> Recorder<'a, S> {
    /// Wraps `inner`; `y_of` reads the height to record from a state.
    pub fn new(inner: &'a S, limit: usize, y_of: fn(&S::State) -> f64) -> Recorder<'a, S> {
        Recorder {
            inner,
            y_of,
            next: AtomicUsize::new(0),
            slots: (0..limit)
                .map(|_| Mutex::new(Trajectory::default()))
                .collect(),
        }
    }

    /// The recorded trajectories, in the order the rollouts started.
    pub fn into_trajectories(self) -> Vec<Trajectory> {
        let n = self.next.into_inner().min(self.slots.len());
        self.slots
            .into_iter()
            .take(n)
            .map(|m| m.into_inner().unwrap_or_else(|e| e.into_inner()))
            .collect()
    }
}

impl<S: Simulator> Simulator for Recorder<'_, S> {
    /// The inner state and the rollout's slot (`usize::MAX`: not recorded).
    type State = (S::State, usize);

    fn num_actions(&self) -> usize {
        self.inner.num_actions()
    }

    fn start(&self, rng: &mut FastRng) -> Self::State {
        let id = self.next.fetch_add(1, Ordering::Relaxed);
        let slot = if id < self.slots.len() {
            id
        } else {
            usize::MAX
        };
        (self.inner.start(rng), slot)
    }

    fn step(&self, state: &mut Self::State, t: usize, action: usize, rng: &mut FastRng) -> Contact {
        let contact = self.inner.step(&mut state.0, t, action, rng);
        let crashed = contact < 0.0;
        if let Some(slot) = self.slots.get(state.1) {
            let mut path = slot.lock().unwrap_or_else(|e| e.into_inner());
            if t == 1 {
                path.first_action = action;
            }
            path.ys.push((self.y_of)(&state.0) as f32);
            path.crashed |= crashed;
        }
        contact
    }
}
