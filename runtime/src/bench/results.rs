//! What a bench measured, as one serialisable type: `results.json` is [`Results`] itself
//! (serde), `results.csv` its rows; the plots and the Markdown table are drawn from it.
//! Nothing in it needs the images, so a `results.json` read back ([`Results::from_json`])
//! can be tabulated and plotted again.

use super::{BenchError, plot, stage_text};
use crate::metrics::{
    ATTENDED, Errors, REL_EPSILON, RegionErrors, finite_or_null, finite_or_null_opt,
};
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// How ꟻLIP's images are tone-mapped, for the records.
pub const FLIP_TONE_MAPPING: &str =
    "linear RGB clamped to [0, 1], sRGB transfer curve, 8 bits (LDR ꟻLIP)";

/// What a row measures.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Role {
    /// The baseline crex.
    Gold,
    /// A measured crex.
    Crex,
    /// A peer renderer's images.
    Peer,
}

impl Role {
    /// `gold`, `crex` or `peer`.
    pub fn name(self) -> &'static str {
        match self {
            Role::Gold => "gold",
            Role::Crex => "crex",
            Role::Peer => "peer",
        }
    }
}

/// Sample counts or time budgets.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Mode {
    /// Levels of samples per pixel.
    Spp,
    /// Levels of wall-clock seconds.
    Time,
}

/// One row: a configuration at a level.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Row {
    /// The scene argument.
    pub scene: String,
    /// The canonical crex, or the peer's name.
    #[serde(rename = "crex")]
    pub label: String,
    /// Gold, crex or peer.
    pub role: Role,
    /// Samples per pixel (reached, for a time budget).
    pub spp: u32,
    /// The time budget of the level, in time mode.
    #[serde(rename = "budget_seconds")]
    pub budget: Option<f64>,
    /// Median wall-clock seconds.
    #[serde(with = "finite_or_null")]
    pub seconds: f64,
    /// Median CPU seconds of the process (all threads).
    #[serde(with = "finite_or_null")]
    pub cpu_seconds: f64,
    /// Median seconds of evaluating the importance map, included in `seconds` and
    /// `cpu_seconds`: a selective crex's map is part of its cost (0 for rows without a map).
    #[serde(with = "finite_or_null")]
    pub map_seconds: f64,
    /// Renders measured.
    pub repeats: usize,
    /// The baseline's time over this row's at the same scene and spp.
    #[serde(with = "finite_or_null_opt")]
    pub speedup: Option<f64>,
    /// Error against the scene's reference: `overall`, `attended`, `elsewhere`.
    #[serde(flatten)]
    pub errors: Errors,
}

/// What a reference is.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum ReferenceKind {
    /// An EXR given.
    File,
    /// The scene's shipped Mitsuba reference.
    Shipped,
    /// Our own render.
    Render,
}

/// A scene's reference, for the records.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ReferenceInfo {
    /// The scene's name.
    pub scene: String,
    /// What it is.
    pub kind: ReferenceKind,
    /// Its file (the cache file of a render).
    pub path: Option<String>,
    /// Its samples per pixel, if known.
    pub spp: Option<u32>,
    /// The crex of a render.
    pub crex: Option<String>,
    /// Whether a render came from the cache.
    pub cached: Option<bool>,
    /// The image size the rows are compared at.
    pub size: (usize, usize),
    /// The size a shipped reference was box-filtered from.
    pub downsampled_from: Option<(usize, usize)>,
    /// mean(variance): the expected MSE of a perfect image against this reference.
    pub noise_mse: Option<f64>,
    /// Its square root.
    pub noise_rmse: Option<f64>,
    /// ꟻLIP's pixels per degree for this scene's images.
    pub flip_ppd: f32,
}

impl ReferenceInfo {
    /// One line on what the reference is and its noise floor.
    pub fn describe(&self) -> String {
        let what = match (self.kind, &self.path) {
            (ReferenceKind::Render, _) => format!(
                "our render of {} at {} spp{}",
                self.crex.as_deref().unwrap_or("?"),
                self.spp.unwrap_or(0),
                if self.cached == Some(true) {
                    " (cached)"
                } else {
                    ""
                }
            ),
            (kind, Some(p)) => format!(
                "{}{} `{p}`{}",
                if kind == ReferenceKind::Shipped {
                    "the scene's Mitsuba reference "
                } else {
                    ""
                },
                self.spp.map(|s| format!("({s} spp)")).unwrap_or_default(),
                self.downsampled_from
                    .map(|(w, h)| format!(", box-filtered from {w}x{h}"))
                    .unwrap_or_default()
            ),
            (_, None) => "a reference".into(),
        };
        match self.noise_mse {
            Some(n) => format!(
                "{}: {what}; its noise floor is MSE {n:.3e} (RMSE {:.3e}): errors near it are the reference's noise, not bias",
                self.scene,
                n.sqrt()
            ),
            None => format!(
                "{}: {what}; its noise is unknown (no variance image), so a floor in the errors may be the reference's",
                self.scene
            ),
        }
    }
}

/// Where ꟻLIP's pixels per degree come from.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum PpdFrom {
    /// The viewing conditions of the task maps, the image filling the screen's width.
    Viewing,
    /// Given (`--flip-ppd`).
    Given,
}

/// ꟻLIP's viewing condition and tone mapping.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct FlipInfo {
    /// Pixels per degree of visual angle of every scene; `None` when the scenes' image
    /// widths give them different ones (each reference has its own, `flip_ppd`).
    pub pixels_per_degree: Option<f32>,
    /// Where they come from.
    pub ppd_from: PpdFrom,
    /// Eye to screen, metres, when they follow from the viewing conditions.
    pub viewing_distance: Option<f64>,
    /// Width of the displayed image, metres, likewise.
    pub screen_width: Option<f64>,
    /// How both images are tone-mapped first.
    pub tone_mapping: String,
}

/// One configuration's time to the target error.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct TargetTime {
    /// The scene argument.
    pub scene: String,
    /// The configuration's label.
    pub crex: String,
    /// Wall-clock seconds, when the levels bracket the target.
    pub seconds: Option<f64>,
    /// Why there is no time.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub note: Option<String>,
}

/// Every configuration's time to one RMSE.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct TargetRmse {
    /// The target.
    pub rmse: f64,
    /// Per scene and configuration, in the rows' order.
    pub times: Vec<TargetTime>,
}

/// Everything a bench run measured, and under which conditions.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Results {
    /// The command that ran.
    pub command: String,
    /// The machine it ran on.
    pub machine: String,
    /// Sample counts or time budgets.
    pub mode: Mode,
    /// Renders per configuration and level.
    pub repeat: usize,
    /// Seed of the measured renders.
    pub seed: u64,
    /// ꟻLIP's conditions.
    pub flip: FlipInfo,
    /// The ε of relMSE.
    pub relmse_epsilon: f64,
    /// The importance source of the masks, as given.
    pub importance: Option<String>,
    /// Importance at or above which a pixel is attended.
    pub attended_threshold: f32,
    /// One per scene, in the rows' order of scenes.
    pub references: Vec<ReferenceInfo>,
    /// Per scene, each configuration at each level (gold first), then the peers.
    pub rows: Vec<Row>,
    /// The time to reach a target RMSE, if one was asked.
    pub target_rmse: Option<TargetRmse>,
}

/// The files [`Results::write`] wrote.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Written {
    /// `results.csv`.
    pub csv: PathBuf,
    /// `results.json`.
    pub json: PathBuf,
    /// The plots' paths without extension: each is written as `.svg` and `.png`.
    pub plots: Vec<PathBuf>,
    /// The Markdown table.
    pub table: Option<PathBuf>,
}

fn csv_field(s: &str) -> String {
    if s.contains([',', '"', '\n', '\r']) {
        format!("\"{}\"", s.replace('"', "\"\""))
    } else {
        s.to_string()
    }
}

/// A number in the shortest form that reads back to the same `f64`; empty when not finite.
fn num(v: f64) -> String {
    if v.is_finite() {
        format!("{v:e}")
    } else {
        String::new()
    }
}

fn opt(v: Option<f64>) -> String {
    v.map(num).unwrap_or_default()
}

/// The columns of each region, suffixed `_attended` and `_elsewhere` for the masked ones.
pub const REGION_COLUMNS: [&str; 5] = ["rmse", "relmse", "flip", "mse", "corrected_mse"];

/// The columns before the regions'.
pub const ROW_COLUMNS: [&str; 10] = [
    "scene",
    "crex",
    "role",
    "spp",
    "budget_seconds",
    "seconds",
    "cpu_seconds",
    "map_seconds",
    "repeats",
    "speedup",
];

fn region_cells(r: Option<&RegionErrors>) -> Vec<String> {
    match r {
        Some(r) => vec![
            num(r.rmse),
            num(r.relmse),
            num(r.flip),
            num(r.mse),
            opt(r.corrected_mse),
        ],
        None => vec![String::new(); REGION_COLUMNS.len()],
    }
}

impl Results {
    /// Whether the rows have attended and elsewhere errors (an importance map was given).
    pub fn masked(&self) -> bool {
        self.importance.is_some()
    }

    /// The scene arguments, in the rows' order.
    pub fn scenes(&self) -> Vec<&str> {
        let mut out: Vec<&str> = Vec::new();
        for r in &self.rows {
            if !out.contains(&r.scene.as_str()) {
                out.push(&r.scene);
            }
        }
        out
    }

    /// `results.csv`: one line per row, masked columns with an importance map.
    pub fn csv(&self) -> String {
        let mut header: Vec<String> = ROW_COLUMNS.iter().map(|s| s.to_string()).collect();
        header.extend(REGION_COLUMNS.iter().map(|s| s.to_string()));
        if self.masked() {
            for region in ["attended", "elsewhere"] {
                header.extend(REGION_COLUMNS.iter().map(|c| format!("{c}_{region}")));
            }
        }
        let mut out = header.join(",");
        out.push('\n');
        for r in &self.rows {
            let mut cells = vec![
                csv_field(&r.scene),
                csv_field(&r.label),
                r.role.name().to_string(),
                r.spp.to_string(),
                opt(r.budget),
                num(r.seconds),
                num(r.cpu_seconds),
                num(r.map_seconds),
                r.repeats.to_string(),
                opt(r.speedup),
            ];
            cells.extend(region_cells(Some(&r.errors.overall)));
            if self.masked() {
                cells.extend(region_cells(r.errors.attended.as_ref()));
                cells.extend(region_cells(r.errors.elsewhere.as_ref()));
            }
            out.push_str(&cells.join(","));
            out.push('\n');
        }
        out
    }

    /// `results.json`: the results, pretty-printed.
    pub fn to_json(&self) -> String {
        serde_json::to_string_pretty(self).expect("the results serialise") + "\n"
    }

    /// Results read back from [`Results::to_json`]'s text.
    pub fn from_json(text: &str) -> Result<Results, BenchError> {
        serde_json::from_str(text).map_err(|e| BenchError(format!("results.json: {e}")))
    }

    /// Writes `out/results.csv`, `out/results.json`, the plots (`out/error_vs_time.svg` and
    /// `.png`, one pair per scene, suffixed with the scene when there are several) and the
    /// Markdown table to `table`: all of them or, on an error, none.
    pub fn write(&self, out: &Path, table: Option<&Path>) -> Result<Written, BenchError> {
        let mut files = crate::output::Outputs::new();
        let csv = out.join("results.csv");
        stage_text(&mut files, &csv, &self.csv())?;
        let json = out.join("results.json");
        stage_text(&mut files, &json, &self.to_json())?;
        let scenes = self.scenes();
        let mut plots = Vec::new();
        for (i, arg) in scenes.iter().enumerate() {
            let rows: Vec<&Row> = self.rows.iter().filter(|r| r.scene == *arg).collect();
            let stem = if scenes.len() == 1 {
                out.join("error_vs_time")
            } else {
                out.join(format!("error_vs_time-{}", slug(arg)))
            };
            let name = self.references.get(i).map_or(*arg, |r| r.scene.as_str());
            plot::stage(
                &mut files,
                &stem,
                &format!("{name}: RMSE against time"),
                &rows,
            )?;
            plots.push(stem);
        }
        if let Some(t) = table {
            if let Some(parent) = t.parent().filter(|p| !p.as_os_str().is_empty()) {
                std::fs::create_dir_all(parent)
                    .map_err(|e| BenchError(format!("--table `{}`: {e}", t.display())))?;
            }
            stage_text(&mut files, t, &super::markdown::markdown(self))?;
        }
        super::commit(files)?;
        Ok(Written {
            csv,
            json,
            plots,
            table: table.map(Path::to_path_buf),
        })
    }
}

fn slug(s: &str) -> String {
    s.chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || c == '-' {
                c
            } else {
                '_'
            }
        })
        .collect()
}

/// The results' conditions that do not depend on the rows.
pub(crate) fn conditions(spec: &super::BenchSpec) -> Results {
    Results {
        command: spec.command.clone(),
        machine: super::machine(),
        mode: if spec.time_mode() {
            Mode::Time
        } else {
            Mode::Spp
        },
        repeat: spec.repeat,
        seed: spec.seed,
        flip: FlipInfo {
            pixels_per_degree: None,
            ppd_from: if spec.flip_ppd.is_some() {
                PpdFrom::Given
            } else {
                PpdFrom::Viewing
            },
            viewing_distance: spec
                .flip_ppd
                .is_none()
                .then_some(spec.viewing.viewing_distance),
            screen_width: spec.flip_ppd.is_none().then_some(spec.viewing.screen_width),
            tone_mapping: FLIP_TONE_MAPPING.into(),
        },
        relmse_epsilon: REL_EPSILON,
        importance: spec.importance.as_ref().map(|i| i.text.clone()),
        attended_threshold: ATTENDED,
        references: Vec::new(),
        rows: Vec::new(),
        target_rmse: None,
    }
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;

    fn region(k: f64) -> RegionErrors {
        RegionErrors {
            pixels: 100 + k as usize,
            mse: 0.01 * k,
            rmse: (0.01 * k).sqrt(),
            relmse: 0.3 / k,
            flip: 0.1 + 0.01 * k,
            corrected_mse: Some(0.009 * k),
        }
    }

    /// A crex row at `spp` with distinct values in every field.
    pub(crate) fn row(scene: &str, label: &str, spp: u32) -> Row {
        Row {
            scene: scene.into(),
            label: label.into(),
            role: Role::Crex,
            spp,
            budget: None,
            seconds: 0.123_456_789 * f64::from(spp),
            cpu_seconds: 0.246_913_578 * f64::from(spp),
            map_seconds: 0.0,
            repeats: 3,
            speedup: None,
            errors: Errors {
                overall: region(f64::from(spp)),
                attended: None,
                elsewhere: None,
            },
        }
    }

    /// Results of four rows on cbox, one of them selective with its regions.
    pub(crate) fn results() -> Results {
        let mut gold = row("cbox", "(DGSTRM)*", 4);
        gold.role = Role::Gold;
        gold.speedup = Some(1.0);
        let mut sel = row("cbox", "TT{TTMRSGD}2", 4);
        sel.speedup = Some(2.5);
        sel.map_seconds = 0.012_345_678_9;
        sel.errors.attended = Some(region(3.0));
        sel.errors.elsewhere = Some(region(5.0));
        let mut peer = row("cbox", "mitsuba, \"llvm\"", 16);
        peer.role = Role::Peer;
        peer.errors.overall.corrected_mse = None;
        let mut budget = row("cbox", "TT{TTMRSGD}2", 7);
        budget.budget = Some(0.1);
        Results {
            command: "crex bench --scene cbox --crex '(DGSTRM)*'".into(),
            machine: "a machine".into(),
            mode: Mode::Spp,
            repeat: 3,
            seed: 0,
            flip: FlipInfo {
                pixels_per_degree: Some(0.707_106_77),
                ppd_from: PpdFrom::Viewing,
                viewing_distance: Some(0.6),
                screen_width: Some(0.5),
                tone_mapping: FLIP_TONE_MAPPING.into(),
            },
            relmse_epsilon: REL_EPSILON,
            importance: Some("file:half.png".into()),
            attended_threshold: ATTENDED,
            references: vec![ReferenceInfo {
                scene: "cbox".into(),
                kind: ReferenceKind::Shipped,
                path: Some("scenes/cbox/ref.exr".into()),
                spp: Some(4096),
                crex: None,
                cached: None,
                size: (32, 32),
                downsampled_from: Some((256, 256)),
                noise_mse: Some(1e-6),
                noise_rmse: Some(1e-3),
                flip_ppd: 0.707_106_77,
            }],
            rows: vec![gold, sel, peer, budget],
            target_rmse: Some(TargetRmse {
                rmse: 0.05,
                times: vec![
                    TargetTime {
                        scene: "cbox".into(),
                        crex: "(DGSTRM)*".into(),
                        seconds: Some(1.5),
                        note: None,
                    },
                    TargetTime {
                        scene: "cbox".into(),
                        crex: "TT{TTMRSGD}2".into(),
                        seconds: None,
                        note: Some("not bracketed".into()),
                    },
                ],
            }),
        }
    }

    #[test]
    fn results_read_back_from_their_json() {
        let r = results();
        let text = r.to_json();
        assert_eq!(Results::from_json(&text).unwrap(), r);
        // The layout readers rely on.
        let v: serde_json::Value = serde_json::from_str(&text).unwrap();
        assert_eq!(v["rows"][1]["crex"], "TT{TTMRSGD}2");
        assert_eq!(v["rows"][1]["attended"]["pixels"], 103);
        assert_eq!(v["rows"][0]["attended"], serde_json::Value::Null);
        assert_eq!(v["rows"][0]["role"], "gold");
        assert_eq!(v["references"][0]["kind"], "shipped");
        assert_eq!(
            v["references"][0]["downsampled_from"],
            serde_json::json!([256, 256])
        );
        assert_eq!(v["flip"]["ppd_from"], "viewing");
        let ppd = v["references"][0]["flip_ppd"].as_f64().unwrap();
        assert_eq!(ppd as f32, 0.707_106_77);
        assert_eq!(v["mode"], "spp");
        assert!(v["target_rmse"]["times"][1].get("note").is_some());
        assert!(v["target_rmse"]["times"][0].get("note").is_none());
    }

    #[test]
    fn non_finite_measurements_are_null_in_json_and_read_back_as_nan() {
        let mut r = results();
        r.rows[0].errors.overall.flip = f64::NAN;
        r.rows[0].seconds = f64::INFINITY;
        r.rows[0].speedup = Some(f64::NAN);
        let text = r.to_json();
        let v: serde_json::Value = serde_json::from_str(&text).unwrap();
        assert_eq!(v["rows"][0]["overall"]["flip"], serde_json::Value::Null);
        assert_eq!(v["rows"][0]["seconds"], serde_json::Value::Null);
        let back = Results::from_json(&text).unwrap();
        assert!(back.rows[0].errors.overall.flip.is_nan() && back.rows[0].seconds.is_nan());
        assert_eq!(back.rows[0].speedup, None);
    }

    /// A CSV line's fields, quotes undone.
    fn fields(line: &str) -> Vec<String> {
        let mut out = vec![String::new()];
        let mut quoted = false;
        let mut chars = line.chars().peekable();
        while let Some(c) = chars.next() {
            match (c, quoted) {
                ('"', true) if chars.peek() == Some(&'"') => {
                    chars.next();
                    out.last_mut().unwrap().push('"');
                }
                ('"', _) => quoted = !quoted,
                (',', false) => out.push(String::new()),
                (c, _) => out.last_mut().unwrap().push(c),
            }
        }
        out
    }

    #[test]
    fn every_csv_cell_reads_back_to_the_value_of_its_row() {
        let r = results();
        let text = r.csv();
        let mut lines = text.lines();
        let header = fields(lines.next().unwrap());
        let col = |name: &str| header.iter().position(|h| h == name).unwrap();
        let lines: Vec<Vec<String>> = lines.map(fields).collect();
        assert_eq!(lines.len(), r.rows.len());
        let number = |s: &str| (!s.is_empty()).then(|| s.parse::<f64>().unwrap());
        for (cells, row) in lines.iter().zip(&r.rows) {
            assert_eq!(cells.len(), header.len());
            let at = |name: &str| cells[col(name)].as_str();
            assert_eq!(at("scene"), row.scene);
            assert_eq!(at("crex"), row.label);
            assert_eq!(at("role"), row.role.name());
            assert_eq!(at("spp").parse::<u32>().unwrap(), row.spp);
            assert_eq!(number(at("budget_seconds")), row.budget);
            assert_eq!(number(at("seconds")), Some(row.seconds));
            assert_eq!(number(at("cpu_seconds")), Some(row.cpu_seconds));
            assert_eq!(number(at("map_seconds")), Some(row.map_seconds));
            assert_eq!(at("repeats").parse::<usize>().unwrap(), row.repeats);
            assert_eq!(number(at("speedup")), row.speedup);
            let regions = [
                ("", Some(row.errors.overall)),
                ("_attended", row.errors.attended),
                ("_elsewhere", row.errors.elsewhere),
            ];
            for (suffix, region) in regions {
                let get = |c: &str| number(at(&format!("{c}{suffix}")));
                assert_eq!(get("rmse"), region.map(|e| e.rmse));
                assert_eq!(get("relmse"), region.map(|e| e.relmse));
                assert_eq!(get("flip"), region.map(|e| e.flip));
                assert_eq!(get("mse"), region.map(|e| e.mse));
                assert_eq!(get("corrected_mse"), region.and_then(|e| e.corrected_mse));
            }
        }
        let unmasked = Results {
            importance: None,
            ..results()
        };
        assert!(!unmasked.csv().lines().next().unwrap().contains("_attended"));
    }

    #[test]
    fn csv_fields_are_quoted_when_needed() {
        assert_eq!(csv_field("(DGSTRM)*"), "(DGSTRM)*");
        assert_eq!(csv_field("a,b"), "\"a,b\"");
        assert_eq!(csv_field("a\"b"), "\"a\"\"b\"");
    }
}
