//! Demonstrations of any system: episodes of observations and the actions taken on them.

use thiserror::Error;

/// One episode: `T` rows of observations and of the actions taken on them, row-major.
#[derive(Clone, Debug, PartialEq)]
pub struct Episode {
    /// `T · n` observations, row t at `[t n, (t + 1) n)`.
    pub observations: Vec<f64>,
    /// `T · J` actions, row t taken on observation row t.
    pub actions: Vec<f64>,
    /// Per row, a label to score the layers against (the expert's phase); never used to train.
    pub labels: Option<Vec<i64>>,
}

/// Episodes that all have `n` observation and `J` action columns, each at least two rows long,
/// every value finite: what [`Demos::new`] checks.
#[derive(Clone, Debug, PartialEq)]
pub struct Demos {
    observation_names: Vec<String>,
    action_names: Vec<String>,
    episodes: Vec<Episode>,
}

/// What is wrong with a set of demonstrations, naming the episode, row and column.
#[derive(Debug, Error, PartialEq)]
pub enum DemoError {
    /// No episode at all.
    #[error("no episode: give at least one episode of two rows or more")]
    Empty,
    /// No observation or no action column.
    #[error("no {what} column: give at least one")]
    NoColumns {
        /// `observation` or `action`.
        what: &'static str,
    },
    /// An array's length is not a whole number of rows, or the observations and actions of an
    /// episode have different row counts.
    #[error(
        "episode {episode}: {observations} observation values for {n} column(s) and {actions} \
         action values for {j} column(s) are not the same whole number of rows; give every \
         episode arrays of shape (T, {n}) and (T, {j})"
    )]
    Ragged {
        /// The episode (0-based).
        episode: usize,
        /// Its observation values.
        observations: usize,
        /// Its action values.
        actions: usize,
        /// Observation columns.
        n: usize,
        /// Action columns.
        j: usize,
    },
    /// An episode too short to learn a time course from.
    #[error(
        "episode {episode} has {rows} row(s): an episode needs at least 2; drop it or join it \
         to its neighbour"
    )]
    TooShort {
        /// The episode (0-based).
        episode: usize,
        /// Its rows.
        rows: usize,
    },
    /// NaN or ±inf somewhere.
    #[error(
        "episode {episode}, row {row}, column {column:?}: {value} is not finite; clean or drop \
         the row"
    )]
    NonFinite {
        /// The episode (0-based).
        episode: usize,
        /// The row in the episode (0-based).
        row: usize,
        /// The column's name.
        column: String,
        /// The value.
        value: f64,
    },
    /// Labels of the wrong length.
    #[error("episode {episode}: {labels} label(s) for {rows} row(s); give one label per row")]
    Labels {
        /// The episode (0-based).
        episode: usize,
        /// Labels given.
        labels: usize,
        /// Rows.
        rows: usize,
    },
}

impl Demos {
    /// Checks `episodes` against the column names: the shapes, at least 2 rows each, finite
    /// values, one label per row where labels are given.
    pub fn new(
        observation_names: Vec<String>,
        action_names: Vec<String>,
        episodes: Vec<Episode>,
    ) -> Result<Demos, DemoError> {
        let (n, j) = (observation_names.len(), action_names.len());
        if episodes.is_empty() {
            return Err(DemoError::Empty);
        }
        for (what, k) in [("observation", n), ("action", j)] {
            if k == 0 {
                return Err(DemoError::NoColumns { what });
            }
        }
        for (e, ep) in episodes.iter().enumerate() {
            let (no, na) = (ep.observations.len(), ep.actions.len());
            let rows = no / n;
            if no % n != 0 || na % j != 0 || na / j != rows {
                return Err(DemoError::Ragged {
                    episode: e,
                    observations: no,
                    actions: na,
                    n,
                    j,
                });
            }
            if rows < 2 {
                return Err(DemoError::TooShort { episode: e, rows });
            }
            if let Some(l) = &ep.labels
                && l.len() != rows
            {
                return Err(DemoError::Labels {
                    episode: e,
                    labels: l.len(),
                    rows,
                });
            }
            for (values, names, width) in [
                (&ep.observations, &observation_names, n),
                (&ep.actions, &action_names, j),
            ] {
                if let Some(i) = values.iter().position(|v| !v.is_finite()) {
                    return Err(DemoError::NonFinite {
                        episode: e,
                        row: i / width,
                        column: names[i % width].clone(),
                        value: values[i],
                    });
                }
            }
        }
        Ok(Demos {
            observation_names,
            action_names,
            episodes,
        })
    }

    /// Unnamed columns: `obs0 …`, `act0 …`.
    pub fn unnamed(n: usize, j: usize, episodes: Vec<Episode>) -> Result<Demos, DemoError> {
        let names = |p: &str, k: usize| (0..k).map(|i| format!("{p}{i}")).collect();
        Demos::new(names("obs", n), names("act", j), episodes)
    }

    /// The observation columns' names (n of them).
    pub fn observation_names(&self) -> &[String] {
        &self.observation_names
    }

    /// The action columns' names (J of them).
    pub fn action_names(&self) -> &[String] {
        &self.action_names
    }

    /// The episodes.
    pub fn episodes(&self) -> &[Episode] {
        &self.episodes
    }

    /// Observation columns n.
    pub fn observation_dim(&self) -> usize {
        self.observation_names.len()
    }

    /// Action columns J.
    pub fn action_dim(&self) -> usize {
        self.action_names.len()
    }

    /// Rows of episode `e`.
    pub fn rows(&self, e: usize) -> usize {
        self.episodes[e].observations.len() / self.observation_dim()
    }

    /// Whether every episode has labels.
    pub fn labelled(&self) -> bool {
        self.episodes.iter().all(|e| e.labels.is_some())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn ep(obs: Vec<f64>, act: Vec<f64>) -> Episode {
        Episode {
            observations: obs,
            actions: act,
            labels: None,
        }
    }

    #[test]
    fn each_bad_input_is_named() {
        let names = |k: &[&str]| k.iter().map(|s| s.to_string()).collect::<Vec<_>>();
        let d = |eps| Demos::new(names(&["x", "v"]), names(&["u"]), eps);
        assert_eq!(d(vec![]), Err(DemoError::Empty));
        let e = d(vec![ep(vec![0.0; 4], vec![0.0; 3])]).unwrap_err();
        assert!(matches!(e, DemoError::Ragged { episode: 0, .. }), "{e}");
        let e = d(vec![
            ep(vec![0.0; 4], vec![0.0; 2]),
            ep(vec![0.0; 2], vec![0.0]),
        ])
        .unwrap_err();
        assert_eq!(
            e,
            DemoError::TooShort {
                episode: 1,
                rows: 1
            }
        );
        let e = d(vec![ep(vec![0.0, 0.0, 0.0, f64::NAN], vec![0.0; 2])]).unwrap_err();
        assert!(e.to_string().contains("row 1, column \"v\": NaN"), "{e}");
        let mut bad = ep(vec![0.0; 4], vec![0.0; 2]);
        bad.labels = Some(vec![0]);
        assert!(matches!(
            d(vec![bad]),
            Err(DemoError::Labels {
                labels: 1,
                rows: 2,
                ..
            })
        ));
        let ok = d(vec![ep(vec![0.0; 6], vec![1.0; 3])]).unwrap();
        assert_eq!(
            (ok.rows(0), ok.observation_dim(), ok.action_dim()),
            (3, 2, 1)
        );
    }
}
