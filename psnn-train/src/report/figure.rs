//! Fig. 3 of the paper as a PNG: mean ACC per method as bars with mean ± SEM error bars, and every
//! seed's ACC as a point over its bar (so the spread over seeds — Fig. 3b — is visible too).
//!
//! Text needs a TrueType font: `PSNN_FONT` (a .ttf path) if set, else DejaVu Sans from the usual
//! system locations; without one the plot fails with [`FigureError::NoFont`] rather than drawing
//! an unlabelled chart.

use plotters::prelude::*;
use std::path::{Path, PathBuf};
use std::sync::OnceLock;

/// One bar of the figure: a method and its ACC over seeds (fractions in [0, 1]).
#[derive(Clone, Debug, PartialEq)]
pub struct MethodAcc {
    /// Method name (`psnn-vcl`, `ann-ewc`, ...).
    pub method: String,
    /// ACC of each seed, in [0, 1].
    pub acc: Vec<f64>,
}

/// Why a figure could not be drawn.
#[derive(Debug)]
pub enum FigureError {
    /// Nothing to plot, or a method with no seeds / an ACC outside [0, 1].
    BadInput(String),
    /// No usable TrueType font was found (set `PSNN_FONT`).
    NoFont,
    /// Drawing or encoding failed.
    Draw(String),
    /// Writing the file failed.
    Io(std::io::Error),
}

impl std::fmt::Display for FigureError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            FigureError::BadInput(s) => write!(f, "bad figure input: {s}"),
            FigureError::NoFont => write!(
                f,
                "no TrueType font found for the figure's text (set PSNN_FONT to a .ttf file)"
            ),
            FigureError::Draw(s) => write!(f, "drawing the figure failed: {s}"),
            FigureError::Io(e) => write!(f, "writing the figure failed: {e}"),
        }
    }
}

impl std::error::Error for FigureError {}

/// Mean and standard error of the mean (0 for one value).
pub fn mean_sem(x: &[f64]) -> (f64, f64) {
    let n = x.len() as f64;
    let mean = x.iter().sum::<f64>() / n;
    if x.len() < 2 {
        return (mean, 0.0);
    }
    let var = x.iter().map(|v| (v - mean) * (v - mean)).sum::<f64>() / (n - 1.0);
    (mean, (var / n).sqrt())
}

const FONT_PATHS: [&str; 3] = [
    "/usr/share/fonts/truetype/dejavu/DejaVuSans.ttf",
    "/usr/share/fonts/TTF/DejaVuSans.ttf",
    "/usr/share/fonts/dejavu/DejaVuSans.ttf",
];

fn ensure_font() -> Result<(), FigureError> {
    static FONT: OnceLock<bool> = OnceLock::new();
    let ok = *FONT.get_or_init(|| {
        let mut candidates: Vec<PathBuf> = Vec::new();
        if let Some(p) = std::env::var_os("PSNN_FONT") {
            candidates.push(p.into());
        }
        candidates.extend(FONT_PATHS.iter().map(PathBuf::from));
        for p in candidates {
            if let Ok(bytes) = std::fs::read(&p) {
                let bytes: &'static [u8] = Box::leak(bytes.into_boxed_slice());
                if plotters::style::register_font("sans-serif", FontStyle::Normal, bytes).is_ok() {
                    return true;
                }
            }
        }
        false
    });
    if ok {
        Ok(())
    } else {
        Err(FigureError::NoFont)
    }
}

fn draw_err<E: std::fmt::Display>(e: E) -> FigureError {
    FigureError::Draw(e.to_string())
}

/// Draw Fig. 3 (ACC per method) to `path` (PNG, `width × height` pixels), written atomically.
pub fn plot_acc(
    path: &Path,
    title: &str,
    methods: &[MethodAcc],
    (width, height): (u32, u32),
) -> Result<(), FigureError> {
    if methods.is_empty() {
        return Err(FigureError::BadInput("no methods".into()));
    }
    for m in methods {
        if m.acc.is_empty() || m.acc.iter().any(|a| !(0.0..=1.0).contains(a)) {
            return Err(FigureError::BadInput(format!(
                "{}: needs ≥ 1 ACC in [0, 1], got {:?}",
                m.method, m.acc
            )));
        }
    }
    ensure_font()?;
    // The encoder picks the format from the extension: keep `.png` on the temporary file.
    let tmp = path.with_extension("tmp.png");
    {
        let root = BitMapBackend::new(&tmp, (width, height)).into_drawing_area();
        root.fill(&WHITE).map_err(draw_err)?;
        let n = methods.len();
        let mut chart = ChartBuilder::on(&root)
            .caption(title, ("sans-serif", 22))
            .margin(12)
            .x_label_area_size(60)
            .y_label_area_size(56)
            .build_cartesian_2d(-0.5f64..(n as f64 - 0.5), 0.0f64..100.0)
            .map_err(draw_err)?;
        let names: Vec<String> = methods.iter().map(|m| m.method.to_uppercase()).collect();
        chart
            .configure_mesh()
            .disable_x_mesh()
            .x_labels(n)
            .x_label_formatter(&|x| {
                let i = x.round();
                if (x - i).abs() < 1e-6 && i >= 0.0 && (i as usize) < names.len() {
                    names[i as usize].clone()
                } else {
                    String::new()
                }
            })
            .y_desc("ACC (%)")
            .y_label_formatter(&|y| format!("{y:.0}"))
            .label_style(("sans-serif", 14))
            .draw()
            .map_err(draw_err)?;
        let palette = Palette99::pick;
        for (i, m) in methods.iter().enumerate() {
            let (mean, sem) = mean_sem(&m.acc);
            let x = i as f64;
            let color = palette(i).mix(0.55);
            chart
                .draw_series(std::iter::once(Rectangle::new(
                    [(x - 0.35, 0.0), (x + 0.35, 100.0 * mean)],
                    color.filled(),
                )))
                .map_err(draw_err)?;
            let (lo, hi) = (100.0 * (mean - sem), 100.0 * (mean + sem));
            let bar = [
                vec![(x, lo), (x, hi)],
                vec![(x - 0.1, lo), (x + 0.1, lo)],
                vec![(x - 0.1, hi), (x + 0.1, hi)],
            ];
            chart
                .draw_series(
                    bar.into_iter()
                        .map(|p| PathElement::new(p, BLACK.stroke_width(2))),
                )
                .map_err(draw_err)?;
            let k = m.acc.len();
            chart
                .draw_series(m.acc.iter().enumerate().map(|(s, &a)| {
                    // Spread the seeds' points evenly across the bar so they do not overlap.
                    let dx = if k > 1 {
                        -0.25 + 0.5 * s as f64 / (k - 1) as f64
                    } else {
                        0.0
                    };
                    Circle::new((x + dx, 100.0 * a), 3, BLACK.filled())
                }))
                .map_err(draw_err)?;
            chart
                .draw_series(std::iter::once(Text::new(
                    format!("{:.1}", 100.0 * mean),
                    (x - 0.2, (100.0 * mean + 100.0 * sem + 3.0).min(97.0)),
                    ("sans-serif", 13),
                )))
                .map_err(draw_err)?;
        }
        root.present().map_err(draw_err)?;
    }
    std::fs::rename(&tmp, path).map_err(FigureError::Io)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn mean_and_sem_known_answer() {
        let (m, s) = mean_sem(&[0.5, 0.7, 0.9]);
        assert!((m - 0.7).abs() < 1e-12);
        // sd = 0.2, sem = 0.2/√3.
        assert!((s - 0.2 / 3f64.sqrt()).abs() < 1e-12);
        assert_eq!(mean_sem(&[0.4]), (0.4, 0.0));
    }

    #[test]
    fn rejects_bad_input() {
        let p = std::env::temp_dir().join("psnn_fig_bad.png");
        assert!(matches!(
            plot_acc(&p, "x", &[], (400, 300)),
            Err(FigureError::BadInput(_))
        ));
        let m = [MethodAcc {
            method: "a".into(),
            acc: vec![1.5],
        }];
        assert!(matches!(
            plot_acc(&p, "x", &m, (400, 300)),
            Err(FigureError::BadInput(_))
        ));
    }

    #[test]
    fn draws_a_png_file_atomically() {
        if ensure_font().is_err() {
            // scripts/test.sh installs a font and sets this: there the check must really run.
            assert!(
                std::env::var_os("PSNN_REQUIRE_FONT").is_none(),
                "no TrueType font found but PSNN_REQUIRE_FONT is set"
            );
            eprintln!("no font on this machine: skipping the drawing check");
            return;
        }
        let dir = std::env::temp_dir().join(format!("psnn_fig_{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let p = dir.join("fig3.png");
        let m = vec![
            MethodAcc {
                method: "ann-naive".into(),
                acc: vec![0.5, 0.6],
            },
            MethodAcc {
                method: "psnn-vcl".into(),
                acc: vec![0.9, 0.88, 0.92],
            },
        ];
        plot_acc(&p, "ACC", &m, (640, 400)).unwrap();
        let bytes = std::fs::read(&p).unwrap();
        assert_eq!(&bytes[..8], b"\x89PNG\r\n\x1a\n");
        assert!(!dir.join("fig3.tmp.png").exists());
        std::fs::remove_dir_all(&dir).ok();
    }
}
