//! A fill running on a background thread, with progress and cancel. The
//! thread works on its own copy of the take, so the UI stays responsive and a
//! failed or cancelled fill leaves the document as it was.

use crate::domain::{Gap, Take};
use crate::fill::{FillError, FillResult, Progress};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, AtomicU32, Ordering};
use std::sync::mpsc::{Receiver, TryRecvError};

pub struct FillJob {
    pub method: String,
    progress: Arc<AtomicU32>,
    cancel: Arc<AtomicBool>,
    rx: Receiver<Result<FillResult, FillError>>,
}

pub enum JobState {
    Running(f32),
    Done(Result<FillResult, FillError>),
}

impl FillJob {
    pub fn start(
        take: Take,
        gaps: Vec<Gap>,
        method: &str,
        smooth: usize,
        repaint: impl Fn() + Send + Sync + 'static,
    ) -> Result<FillJob, crate::methods::MethodError> {
        let m = crate::methods::MethodSpec::parse(method)?
            .build(&crate::methods::BuildContext { smooth: Some(smooth), ..Default::default() })?;
        let progress = Arc::new(AtomicU32::new(0));
        let cancel = Arc::new(AtomicBool::new(false));
        let (tx, rx) = std::sync::mpsc::channel();
        let (p, c) = (progress.clone(), cancel.clone());
        std::thread::spawn(move || {
            let report = |f: f32| {
                p.store(f.to_bits(), Ordering::Relaxed);
                repaint();
            };
            let r = m.fill(&take, &gaps, &Progress { report: &report, cancel: &c });
            let _ = tx.send(r);
            repaint();
        });
        Ok(FillJob { method: method.to_string(), progress, cancel, rx })
    }

    pub fn progress(&self) -> f32 {
        f32::from_bits(self.progress.load(Ordering::Relaxed))
    }

    pub fn cancel(&self) {
        self.cancel.store(true, Ordering::Relaxed);
    }

    pub fn poll(&self) -> JobState {
        match self.rx.try_recv() {
            Ok(r) => JobState::Done(r),
            Err(TryRecvError::Empty) => JobState::Running(self.progress()),
            Err(TryRecvError::Disconnected) => JobState::Done(Err(FillError::Failed("fill thread stopped".into()))),
        }
    }
}
