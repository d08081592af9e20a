//! A promise: a value that one thread computes and others wait for, which
//! never leaves a waiter waiting for ever: if the computing thread stops
//! without a value (a panic), waiters get `None`. `jacobian_x` waits so
//! for the operation count of `rhs_and_jacobians` when the two sections
//! are built on two threads.

use std::sync::{Condvar, Mutex, MutexGuard};

/// A value of type `T`, published once by [`Promise::fulfiller`]'s guard.
pub struct Promise<T> {
    state: Mutex<State<T>>,
    ready: Condvar,
}

enum State<T> {
    Pending,
    Done(Option<T>),
}

/// Publishes its value when dropped: the value if [`Fulfiller::set`] was
/// called, else none (so a panic on the way still wakes the waiters).
pub struct Fulfiller<'h, T> {
    to: &'h Promise<T>,
    value: Option<T>,
}

impl<T: Clone> Promise<T> {
    pub fn new() -> Promise<T> {
        Promise { state: Mutex::new(State::Pending), ready: Condvar::new() }
    }

    fn lock(&self) -> MutexGuard<'_, State<T>> {
        self.state.lock().unwrap_or_else(|e| e.into_inner())
    }

    /// The guard through which the computing thread publishes.
    pub fn fulfiller(&self) -> Fulfiller<'_, T> {
        Fulfiller { to: self, value: None }
    }

    /// Waits until the value is published: `Some` of it, or `None` if its
    /// fulfiller was dropped without one.
    pub fn wait(&self) -> Option<T> {
        let mut g = self.lock();
        loop {
            match &*g {
                State::Pending => g = self.ready.wait(g).unwrap_or_else(|e| e.into_inner()),
                State::Done(v) => return v.clone(),
            }
        }
    }
}

impl<T> Fulfiller<'_, T> {
    pub fn set(&mut self, value: T) {
        self.value = Some(value);
    }
}

impl<T> Drop for Fulfiller<'_, T> {
    fn drop(&mut self) {
        let mut g = self.to.state.lock().unwrap_or_else(|e| e.into_inner());
        *g = State::Done(self.value.take());
        self.to.ready.notify_all();
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::sync::{Arc, mpsc};
    use std::time::Duration;

    /// `wait` on another thread, its result sent back (a waiter that
    /// waits for ever fails the test instead of hanging it).
    fn waiter(h: &Arc<Promise<u32>>) -> mpsc::Receiver<Option<u32>> {
        let (tx, rx) = mpsc::channel();
        let h = Arc::clone(h);
        std::thread::spawn(move || tx.send(h.wait()));
        rx
    }

    #[test]
    fn waiters_get_the_value_or_none_if_its_thread_panics() {
        let h = Arc::new(Promise::<u32>::new());
        let rx = waiter(&h);
        std::thread::sleep(Duration::from_millis(20));
        assert!(rx.try_recv().is_err(), "nothing is published yet");
        let mut p = h.fulfiller();
        p.set(7);
        drop(p);
        assert_eq!(rx.recv_timeout(Duration::from_secs(10)), Ok(Some(7)));
        assert_eq!(h.wait(), Some(7), "a late waiter gets it too");

        let h = Arc::new(Promise::<u32>::new());
        let rx = waiter(&h);
        let h2 = Arc::clone(&h);
        let computer = std::thread::spawn(move || {
            let _p = h2.fulfiller();
            std::thread::sleep(Duration::from_millis(20));
            panic!("the computation fails");
        });
        assert!(computer.join().is_err());
        assert_eq!(rx.recv_timeout(Duration::from_secs(10)), Ok(None), "the waiter must not wait for ever");
    }
}
