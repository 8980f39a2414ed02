//! What a run writes: one CSV row per sample (streamed), the series kept for the plots
//! and the summary's statistics (tip maxima, drive forces, energy balance).

use std::cell::RefCell;
use std::rc::Rc;

use crate::integrate::ObserverError;
use crate::model::Model;
use crate::output::{CsvWriter, LinePlot, Panel, Series};

use super::core::Core;
use super::plan::{DampingLaw, Plan};
use super::reduced::FracTrace;
use super::validity::ValidityMonitor;

/// Largest |value| of a sampled signal, refined between samples.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct Peak {
    pub value: f64,
    pub t: f64,
}

/// The channel of a field's value at the end of its domain.
pub(crate) fn tip_column(field: &str) -> String {
    format!("{field}_tip")
}

/// Where a CSV column's value comes from in a sample.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) enum Source {
    Time,
    /// An ODE coordinate (by its index in the model's state) and its rate.
    Coordinate(usize),
    Rate(usize),
    /// A field's value at its domain's end (the model's field index).
    Tip(usize),
    Energy,
    /// A modal amplitude and its rate (by index in the model's state).
    Mode(usize),
    ModeRate(usize),
    /// An input's value (by index in the scene's inputs).
    Input(usize),
    /// The generalized force holding a prescribed coordinate (by index into `plan.held`).
    Drive(usize),
    Kinetic,
    Potential,
    /// An energy channel's accumulated work (by index in `plan.channels`).
    Channel(usize),
    Residual,
}

/// One column of `timeseries.csv`: its name and its source. The header and every row are
/// made from this one list, so they cannot drift apart.
#[derive(Clone, Debug)]
pub(crate) struct Column {
    pub name: String,
    pub source: Source,
}

/// The CSV columns, in order.
pub(crate) fn columns(plan: &Plan) -> Vec<Column> {
    let col = |name: String, source| Column { name, source };
    let mut h = vec![col("t".into(), Source::Time)];
    for (name, i) in &plan.odes {
        h.push(col(name.clone(), Source::Coordinate(*i)));
        h.push(col(format!("{name}_dot"), Source::Rate(*i)));
    }
    for (field, fi) in &plan.fields {
        h.push(col(tip_column(field), Source::Tip(*fi)));
    }
    h.push(col("energy".into(), Source::Energy));
    for &i in &plan.modal {
        h.push(col(plan.names[i].clone(), Source::Mode(i)));
    }
    for &i in &plan.modal {
        h.push(col(format!("{}_dot", plan.names[i]), Source::ModeRate(i)));
    }
    for (k, name) in plan.input_names.iter().enumerate() {
        h.push(col(name.clone(), Source::Input(k)));
    }
    for (k, hc) in plan.held.iter().enumerate().filter(|(_, h)| h.prescribed) {
        h.push(col(
            format!("{}_drive", plan.names[hc.index]),
            Source::Drive(k),
        ));
    }
    h.push(col("kinetic_energy".into(), Source::Kinetic));
    h.push(col("potential_energy".into(), Source::Potential));
    for (k, c) in plan.channels.iter().enumerate() {
        h.push(col(c.column.clone(), Source::Channel(k)));
    }
    h.push(col("energy_residual".into(), Source::Residual));
    h
}

/// The CSV header.
pub(crate) fn header(plan: &Plan) -> Vec<String> {
    columns(plan).into_iter().map(|c| c.name).collect()
}

pub(crate) struct Recorder<'a> {
    core: Core<'a>,
    csv: CsvWriter,
    columns: Vec<Column>,
    row: Vec<f64>,
    trace: Rc<RefCell<FracTrace>>,
    fm: Vec<f64>,
    keep_series: bool,
    // Series.
    pub t: Vec<f64>,
    pub odes: Vec<Vec<f64>>,
    pub tips: Vec<Vec<f64>>,
    /// Per field, the tip channel's name (the CSV column `<field>_tip`, the plot's label)
    /// and its plot axis, from the spec's field names (never by position).
    tip_labels: Vec<(String, String)>,
    pub drives: Vec<Vec<f64>>,
    pub delta_e: Vec<f64>,
    pub work_in: Vec<f64>,
    pub dissipated: Vec<f64>,
    pub residual: Vec<f64>,
    // Energy statistics.
    pub e0: f64,
    v0: f64,
    pub e_last: f64,
    pub channel_last: Vec<f64>,
    pub scale: f64,
    /// Largest |T| + |V| over the samples: the energy the state holds, whose rounding and
    /// solver tolerance bound what the balance can resolve.
    pub held: f64,
    pub max_residual: f64,
    pub last_residual: f64,
    pub samples: u64,
    pub t_last: f64,
    pub validity: ValidityMonitor,
}

impl<'a> Recorder<'a> {
    pub fn new(
        model: &'a dyn Model,
        plan: &'a Plan,
        csv: CsvWriter,
        trace: Rc<RefCell<FracTrace>>,
        keep_series: bool,
        validity: ValidityMonitor,
    ) -> Self {
        let drives = plan.held.iter().filter(|h| h.prescribed).count();
        Recorder {
            core: Core::new(model, plan),
            columns: columns(plan),
            row: Vec::with_capacity(csv.columns()),
            csv,
            trace,
            fm: vec![0.0; plan.modal.len() + model.frac_products().len()],
            keep_series,
            t: Vec::new(),
            odes: vec![Vec::new(); plan.odes.len()],
            tips: vec![Vec::new(); plan.fields.len()],
            tip_labels: plan
                .fields
                .iter()
                .map(|(field, _)| (tip_column(field), format!("{field}(L)")))
                .collect(),
            drives: vec![Vec::new(); drives],
            delta_e: Vec::new(),
            work_in: Vec::new(),
            dissipated: Vec::new(),
            residual: Vec::new(),
            e0: f64::NAN,
            v0: f64::NAN,
            e_last: f64::NAN,
            channel_last: vec![0.0; plan.channels.len()],
            scale: 0.0,
            held: 0.0,
            max_residual: 0.0,
            last_residual: 0.0,
            samples: 0,
            t_last: f64::NAN,
            validity,
        }
    }

    pub(crate) fn into_csv(self) -> CsvWriter {
        self.csv
    }

    /// One sample: y = (reduced positions, reduced velocities).
    pub fn sample(&mut self, t: f64, y: &[f64]) -> Result<(), ObserverError> {
        let plan = self.core.plan;
        let nf = plan.n_free();
        let nr = y.len() / 2;
        let (qr, vr) = y.split_at(nr);
        let c = &mut self.core;
        c.fill(t, &qr[..nf], Some(&vr[..nf]));
        self.validity.sample(t, &c.q);
        c.eval_inputs(t);
        match plan.damping {
            DampingLaw::Off => {}
            DampingLaw::KelvinVoigt => {
                let n = c.n;
                c.frac[..n].copy_from_slice(&c.u);
                c.products.rates(&c.q, &c.u, &mut c.frac[n..]);
            }
            DampingLaw::Fractional { .. } => {
                self.trace.borrow().at(t, &mut self.fm);
                for (k, &i) in plan.modal.iter().enumerate() {
                    c.frac[i] = self.fm[k];
                }
                let (n, nm) = (c.n, plan.modal.len());
                c.frac[n..].copy_from_slice(&self.fm[nm..]);
            }
        }
        c.forces(t)?;
        c.mass()?;
        c.solve_free()?;
        self.validity
            .sample_pruned(
                c.model,
                &crate::model::Point {
                    t,
                    q: &c.q,
                    u: &c.u,
                    inputs: &c.inputs,
                    frac: &c.frac,
                    effects: plan.effects,
                },
                &c.a,
            )
            .map_err(super::core::model_error)?;
        let ke = c.kinetic_energy();
        let pe = c.model.potential_energy(&c.q, plan.effects)?;
        let e = ke + pe;
        if self.samples == 0 {
            self.e0 = e;
            self.v0 = pe;
        }
        let mut w_in = 0.0;
        let mut diss = 0.0;
        let mut scale = ke.max((pe - self.v0).abs());
        for (k, ch) in plan.channels.iter().enumerate() {
            let w = vr[nf + k];
            self.channel_last[k] = w;
            scale = scale.max(w.abs());
            if ch.sign() > 0.0 {
                w_in += w;
            } else {
                diss += w;
            }
        }
        let residual = (e - self.e0) - w_in + diss;
        self.scale = self.scale.max(scale);
        self.held = self.held.max(ke.abs() + pe.abs());
        self.max_residual = self.max_residual.max(residual.abs());
        self.last_residual = residual;
        self.e_last = e;

        let row = &mut self.row;
        row.clear();
        for col in &self.columns {
            row.push(match col.source {
                Source::Time => t,
                Source::Coordinate(i) | Source::Mode(i) => c.q[i],
                Source::Rate(i) | Source::ModeRate(i) => c.u[i],
                Source::Tip(fi) => c.model.tip_value(fi, &c.q),
                Source::Energy => e,
                Source::Input(k) => c.inputs[k],
                Source::Drive(h) => c.drive(h),
                Source::Kinetic => ke,
                Source::Potential => pe,
                Source::Channel(k) => self.channel_last[k],
                Source::Residual => residual,
            });
        }
        self.csv.write_row(row)?;

        // Tips and drives are always kept (peaks); the rest only for plots.
        self.t.push(t);
        let (mut tip, mut drive) = (0, 0);
        for (col, &v) in self.columns.iter().zip(row.iter()) {
            match col.source {
                Source::Tip(_) => {
                    self.tips[tip].push(v);
                    tip += 1;
                }
                Source::Drive(_) => {
                    self.drives[drive].push(v);
                    drive += 1;
                }
                _ => {}
            }
        }
        if self.keep_series {
            for (k, (_, i)) in plan.odes.iter().enumerate() {
                self.odes[k].push(c.q[*i]);
            }
            self.delta_e.push(e - self.e0);
            self.work_in.push(w_in);
            self.dissipated.push(diss);
            self.residual.push(residual);
        }
        self.samples += 1;
        self.t_last = t;
        Ok(())
    }

    /// Peak of |series| with the time it occurs.
    pub fn peak(&self, series: &[f64]) -> Peak {
        peak(&self.t, series)
    }

    /// The three plots: hub angle (every scalar coordinate), tip deflections, energy.
    pub fn plots<'s>(&'s self, plan: &'s Plan) -> Vec<(&'static str, LinePlot<'s>)> {
        let mut out = Vec::new();
        if self.t.is_empty() || !self.keep_series {
            return out;
        }
        // Each scalar coordinate on its own axis, named as the spec names it.
        let panels: Vec<Panel> = plan
            .odes
            .iter()
            .enumerate()
            .map(|(k, (name, _))| Panel {
                y_label: name,
                series: vec![Series {
                    label: name,
                    x: &self.t,
                    y: &self.odes[k],
                }],
            })
            .collect();
        if !panels.is_empty() {
            out.push((
                "hub_angle.svg",
                LinePlot {
                    title: "Hub coordinates",
                    x_label: "t (s)",
                    panels,
                    size: None,
                },
            ));
        }
        let panels: Vec<Panel> = self
            .tip_labels
            .iter()
            .enumerate()
            .map(|(k, (label, axis))| Panel {
                y_label: axis,
                series: vec![Series {
                    label,
                    x: &self.t,
                    y: &self.tips[k],
                }],
            })
            .collect();
        if !panels.is_empty() {
            out.push((
                "tip_deflections.svg",
                LinePlot {
                    title: "Tip deflections",
                    x_label: "t (s)",
                    panels,
                    size: None,
                },
            ));
        }
        out.push((
            "energy_balance.svg",
            LinePlot {
                title: "Energy balance",
                x_label: "t (s)",
                panels: vec![
                    Panel {
                        y_label: "energy (J)",
                        series: vec![
                            Series {
                                label: "E - E(0)",
                                x: &self.t,
                                y: &self.delta_e,
                            },
                            Series {
                                label: "work in",
                                x: &self.t,
                                y: &self.work_in,
                            },
                            Series {
                                label: "dissipated",
                                x: &self.t,
                                y: &self.dissipated,
                            },
                        ],
                    },
                    Panel {
                        y_label: "residual (J)",
                        series: vec![Series {
                            label: "E - E(0) - work + dissipated",
                            x: &self.t,
                            y: &self.residual,
                        }],
                    },
                ],
                size: None,
            },
        ));
        out
    }
}

/// Peak of |y| over samples; refined by the parabola through the peak sample and its two
/// neighbours (the samples come from the integrator's dense output, so the parabola's
/// error, O(h³) in the sampling interval h, is below that of the raw sample's O(h²)).
pub fn peak(t: &[f64], y: &[f64]) -> Peak {
    let mut best: Option<usize> = None;
    for (k, v) in y.iter().enumerate() {
        if !v.is_finite() {
            continue;
        }
        match best {
            Some(b) if v.abs() <= y[b].abs() => {}
            _ => best = Some(k),
        }
    }
    let Some(k) = best else {
        return Peak {
            value: f64::NAN,
            t: f64::NAN,
        };
    };
    let raw = Peak {
        value: y[k].abs(),
        t: t[k],
    };
    if k == 0 || k + 1 >= y.len() {
        return raw;
    }
    let (t0, t1, t2) = (t[k - 1], t[k], t[k + 1]);
    let (y0, y1, y2) = (y[k - 1], y[k], y[k + 1]);
    // Newton form: p(s) = y1 + b (s - t1) + c (s - t1)^2 ... through the three points.
    let d01 = (y1 - y0) / (t1 - t0);
    let d12 = (y2 - y1) / (t2 - t1);
    let c = (d12 - d01) / (t2 - t0);
    if c == 0.0 || !c.is_finite() {
        return raw;
    }
    // p(s) = y1 + d01 (s - t1) + c (s - t1)(s - t0)  →  p'(s) = d01 + c (2s - t0 - t1).
    let s = 0.5 * (t0 + t1) - d01 / (2.0 * c);
    if !(s > t0 && s < t2) {
        return raw;
    }
    let value = (y1 + d01 * (s - t1) + c * (s - t1) * (s - t0)).abs();
    if value >= raw.value {
        Peak { value, t: s }
    } else {
        raw
    }
}
