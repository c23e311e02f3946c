//! The certificate over C_d as a job ([`CertifyJob`]): the resumable [`Certifier`] in
//! slices (Stop keeps what it proved), or the whole run on a web worker, answered as the
//! JSON of its result.

use super::request::{Remote, RemoteError, Request};
use super::resumable::Resumable;
use crate::core::model::scenario::Scenario;
use crate::core::model::system::System;
use crate::core::verify::certify::{Certificate, Certifier, CertifyError, CertifyOptions};

/// The certificate over C_d as a job: the certifier advances here in slices (and can be
/// stopped for what it proved so far), or the whole run goes to a web worker, which runs it
/// at full speed and answers with the certificate.
pub struct CertifyJob {
    certifier: Certifier,
    scenario: Scenario,
    options: CertifyOptions,
    answer: Option<Certificate>,
}

impl CertifyJob {
    /// The certificate of `sys` with `options`.
    pub fn new(sys: &System, options: CertifyOptions) -> Result<Self, CertifyError> {
        Ok(Self {
            certifier: Certifier::new(sys, options.clone())?,
            scenario: sys.scenario.clone(),
            options,
            answer: None,
        })
    }

    /// Boxes evaluated so far here (0 while a worker has the run).
    pub fn evaluated(&self) -> usize {
        self.certifier.evaluated()
    }
}

impl Resumable for CertifyJob {
    type Output = Certificate;

    fn advance(&mut self, budget_secs: f64) -> bool {
        self.answer.is_some() || self.certifier.step_for(budget_secs)
    }

    fn finish(self) -> Certificate {
        self.answer.unwrap_or_else(|| self.certifier.finish())
    }
}

impl Remote for CertifyJob {
    fn request(&mut self) -> Option<Request> {
        Some(Request::Certify {
            scenario: self.scenario.clone(),
            options: self.options.clone(),
        })
    }

    fn absorb(&mut self, reply: &[u8]) -> Result<(), RemoteError> {
        let out: Result<Certificate, String> =
            serde_json::from_slice(reply).map_err(|e| RemoteError::Malformed(e.to_string()))?;
        self.answer = Some(out.map_err(RemoteError::Worker)?);
        Ok(())
    }
}
