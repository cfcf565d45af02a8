//! A time budget per plan (`plan_timeout`): the planner runs on a thread of its own, and a
//! plan that is not back within the budget is a planner error (the agent brakes) instead
//! of a step that never ends. A plan still running at the next step fails that step too;
//! its late answer is dropped. Timing is the one thing here that is not deterministic:
//! results are bit-identical only while no plan runs out of time.

use std::panic::{AssertUnwindSafe, catch_unwind};
use std::sync::Arc;
use std::sync::mpsc::{self, Receiver, RecvTimeoutError, Sender, TryRecvError};
use std::time::Duration;

use super::{EgoView, External, Observation, ObservedAgent, Plan, Planner, PlannerError};
use crate::map::Map;

/// An [`Observation`] that owns its data, to cross to the planner's thread.
struct Owned {
    step: u64,
    time: f64,
    dt: f64,
    ego: EgoView,
    others: Vec<ObservedAgent>,
    map: Arc<Map>,
}

enum Request {
    Plan(Owned),
    Reset,
    Recycle(Plan),
}

/// A planner with a time budget per plan (see the module docs).
pub struct Deadline {
    budget: Duration,
    map: Arc<Map>,
    requests: Sender<Request>,
    replies: Receiver<Result<Plan, PlannerError>>,
    /// The step whose plan is still running, if one is.
    running: Option<u64>,
    max_observed: Option<usize>,
}

impl Deadline {
    /// Runs `inner` on a thread of its own; each plan may take `budget_s` seconds of wall
    /// time. `map` is the map the observations will show (one copy is made if they show
    /// another). Fails only when no thread can be started.
    pub fn new(
        mut inner: Box<dyn Planner>,
        budget_s: f64,
        map: Arc<Map>,
    ) -> Result<Self, PlannerError> {
        let max_observed = inner.max_observed();
        let (requests, inbox) = mpsc::channel::<Request>();
        let (outbox, replies) = mpsc::channel();
        std::thread::Builder::new()
            .name("ipgsim-planner".into())
            .spawn(move || {
                // Ends when the simulation drops its end of the channel.
                while let Ok(request) = inbox.recv() {
                    match request {
                        Request::Plan(o) => {
                            let obs = Observation {
                                step: o.step,
                                time: o.time,
                                dt: o.dt,
                                ego: o.ego,
                                others: &o.others,
                                map: &o.map,
                            };
                            let reply = catch_unwind(AssertUnwindSafe(|| inner.plan(&obs)))
                                .unwrap_or_else(|panic| {
                                    Err(PlannerError(crate::planner::panic_text(&panic)))
                                });
                            if outbox.send(reply).is_err() {
                                return;
                            }
                        }
                        Request::Reset => inner.reset(),
                        Request::Recycle(old) => inner.recycle(old),
                    }
                }
            })
            .map_err(|e| PlannerError(format!("cannot start a planner thread: {e}")))?;
        Ok(Self {
            budget: Duration::from_secs_f64(budget_s),
            map,
            requests,
            replies,
            running: None,
            max_observed,
        })
    }

    fn gone() -> PlannerError {
        PlannerError("the planner's thread has ended".into())
    }
}

impl Planner for Deadline {
    fn plan(&mut self, obs: &Observation<'_>) -> Result<Plan, PlannerError> {
        let budget = self.budget.as_secs_f64();
        if let Some(step) = self.running {
            match self.replies.try_recv() {
                Ok(_late) => self.running = None,
                Err(TryRecvError::Empty) => {
                    return Err(PlannerError(format!(
                        "still planning step {step}, past plan_timeout ({budget} s)"
                    )));
                }
                Err(TryRecvError::Disconnected) => return Err(Self::gone()),
            }
        }
        if !std::ptr::eq(obs.map, &*self.map) {
            self.map = Arc::new(obs.map.clone());
        }
        let owned = Owned {
            step: obs.step,
            time: obs.time,
            dt: obs.dt,
            ego: obs.ego,
            others: obs.others.to_vec(),
            map: self.map.clone(),
        };
        self.requests
            .send(Request::Plan(owned))
            .map_err(|_| Self::gone())?;
        match self.replies.recv_timeout(self.budget) {
            Ok(reply) => reply,
            Err(RecvTimeoutError::Timeout) => {
                self.running = Some(obs.step);
                Err(PlannerError(format!(
                    "no plan within plan_timeout ({budget} s); the agent brakes"
                )))
            }
            Err(RecvTimeoutError::Disconnected) => Err(Self::gone()),
        }
    }

    fn reset(&mut self) {
        let _ = self.requests.send(Request::Reset);
    }

    fn max_observed(&self) -> Option<usize> {
        self.max_observed
    }

    fn recycle(&mut self, old: Plan) {
        let _ = self.requests.send(Request::Recycle(old));
    }

    fn as_external(&mut self) -> Option<&mut External> {
        None
    }
}
