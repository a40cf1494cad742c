//! The stage's one entry: [`tonemap`] applies an [`Operator`] (an operator with its
//! parameters) and says which display encoding its output still needs; [`ToneOptions`] lays the
//! options a front end was given over the chosen operator's defaults, refusing those that do
//! not apply to it.

use crate::{
    clahe_tonemap, drago, drago_gamma_in_place, encode_u16, encode_u8, exposure, gamma_minmax,
    mantiuk06, reinhard_devlin, reinhard_global, reinhard_local, retina, validate_gamma,
    ClaheError, ClaheParams, ClaheTonemapParams, ClaheTonemapReport, ContrastProcessing,
    DevlinMode, DevlinParams, DevlinReport, DragoMode, DragoParams, DragoReport, Encoding,
    ExposureParams, ExposureReport, Mantiuk06Params, Mantiuk06Report, Metering, ParamError,
    ReinhardLocalParams, ReinhardLocalReport, ReinhardParams, ReinhardReport, RetinaParams,
    RetinaReport, Validate,
};
use hdrkit_core::{CodeData, CodeImage, Radiance};

/// The tone-mapping operators, by name.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
#[non_exhaustive]
pub enum OperatorKind {
    /// Reinhard et al. 2002, global photographic operator ([`reinhard_global`]); the default.
    #[default]
    Reinhard,
    /// Reinhard et al. 2002, local operator: dodging and burning ([`reinhard_local`]).
    ReinhardLocal,
    /// Reinhard & Devlin 2005 photoreceptor operator ([`reinhard_devlin`]).
    Devlin,
    /// Drago et al. 2003 adaptive logarithmic mapping ([`drago`]).
    Drago,
    /// Mantiuk et al. 2006 contrast-domain operator ([`mantiuk06`]).
    Mantiuk,
    /// The stereo seed's retina model with gamma and histogram stretch ([`retina`]).
    Retina,
    /// CLAHE on log-luminance ([`clahe_tonemap`]).
    Clahe,
    /// Plain exposure scaling ([`exposure`]).
    Exposure,
    /// Min-max normalisation and a power gamma, OpenCV's plain `Tonemap` ([`gamma_minmax`]).
    Gamma,
}

hdrkit_core::named_enum!(OperatorKind, "tone-mapping operator", {
    Reinhard => "reinhard",
    ReinhardLocal => "reinhard-local",
    Devlin => "devlin",
    Drago => "drago",
    Mantiuk => "mantiuk",
    Retina => "retina",
    Clahe => "clahe",
    Exposure => "exposure",
    Gamma => "gamma",
});

/// Parameters of the gamma operator ([`gamma_minmax`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GammaParams {
    /// The power law's γ: output `x^(1/γ)` after min-max normalisation. Default 2.2 (OpenCV).
    pub gamma: f32,
}

impl Default for GammaParams {
    fn default() -> Self {
        GammaParams { gamma: 2.2 }
    }
}

impl Validate for GammaParams {
    fn validate(&self) -> Result<(), ParamError> {
        validate_gamma(self.gamma)
    }
}

/// An operator with its parameters: what [`tonemap`] applies.
#[derive(Clone, Debug, PartialEq)]
#[non_exhaustive]
pub enum Operator {
    /// [`reinhard_global`].
    Reinhard(ReinhardParams),
    /// [`reinhard_local`].
    ReinhardLocal(ReinhardLocalParams),
    /// [`reinhard_devlin`].
    Devlin(DevlinParams),
    /// [`drago`]; without a display encoding its output goes through the paper's Rec. 709-like
    /// curve ([`drago_gamma_in_place`]).
    Drago(DragoParams),
    /// [`mantiuk06`].
    Mantiuk(Mantiuk06Params),
    /// [`retina`]: its gamma is part of the operator, so its output needs no encoding.
    Retina(RetinaParams),
    /// [`clahe_tonemap`]: the equalisation and the display it equalises for.
    Clahe(ClaheParams, ClaheTonemapParams),
    /// [`exposure`].
    Exposure(ExposureParams),
    /// [`gamma_minmax`]: its power law is its encoding.
    Gamma(GammaParams),
}

impl Operator {
    /// The operator with its paper's defaults.
    pub fn new(kind: OperatorKind) -> Operator {
        match kind {
            OperatorKind::Reinhard => Operator::Reinhard(Default::default()),
            OperatorKind::ReinhardLocal => Operator::ReinhardLocal(Default::default()),
            OperatorKind::Devlin => Operator::Devlin(Default::default()),
            OperatorKind::Drago => Operator::Drago(Default::default()),
            OperatorKind::Mantiuk => Operator::Mantiuk(Default::default()),
            OperatorKind::Retina => Operator::Retina(Default::default()),
            OperatorKind::Clahe => Operator::Clahe(Default::default(), Default::default()),
            OperatorKind::Exposure => Operator::Exposure(Default::default()),
            OperatorKind::Gamma => Operator::Gamma(Default::default()),
        }
    }

    /// Which operator this is.
    pub fn kind(&self) -> OperatorKind {
        match self {
            Operator::Reinhard(_) => OperatorKind::Reinhard,
            Operator::ReinhardLocal(_) => OperatorKind::ReinhardLocal,
            Operator::Devlin(_) => OperatorKind::Devlin,
            Operator::Drago(_) => OperatorKind::Drago,
            Operator::Mantiuk(_) => OperatorKind::Mantiuk,
            Operator::Retina(_) => OperatorKind::Retina,
            Operator::Clahe(..) => OperatorKind::Clahe,
            Operator::Exposure(_) => OperatorKind::Exposure,
            Operator::Gamma(_) => OperatorKind::Gamma,
        }
    }

    /// Every parameter within its documented range (the first one that is not, otherwise).
    pub fn validate(&self) -> Result<(), ParamError> {
        match self {
            Operator::Reinhard(p) => p.validate(),
            Operator::ReinhardLocal(p) => p.validate(),
            Operator::Devlin(p) => p.validate(),
            Operator::Drago(p) => p.validate(),
            Operator::Mantiuk(p) => p.validate(),
            Operator::Retina(p) => p.validate(),
            Operator::Clahe(p, t) => p.validate().and_then(|_| t.validate()),
            Operator::Exposure(p) => p.validate(),
            Operator::Gamma(p) => p.validate(),
        }
    }

    /// Whether the operator brings its own output curve (retina's gamma, the gamma operator),
    /// so that a display encoding cannot be laid over it.
    pub fn encodes_itself(&self) -> bool {
        matches!(self, Operator::Retina(_) | Operator::Gamma(_))
    }
}

/// What an operator reported about its run (serialised as the inner report's fields).
#[derive(Clone, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize), serde(untagged))]
#[non_exhaustive]
pub enum Report {
    /// [`reinhard_global`]'s.
    Reinhard(ReinhardReport),
    /// [`reinhard_local`]'s.
    ReinhardLocal(ReinhardLocalReport),
    /// [`reinhard_devlin`]'s.
    Devlin(DevlinReport),
    /// [`drago`]'s.
    Drago(DragoReport),
    /// [`mantiuk06`]'s.
    Mantiuk(Mantiuk06Report),
    /// [`retina`]'s.
    Retina(RetinaReport),
    /// [`clahe_tonemap`]'s.
    Clahe(ClaheTonemapReport),
    /// [`exposure`]'s.
    Exposure(ExposureReport),
    /// The gamma operator reports nothing.
    Gamma,
}

/// Bits per sample of a picture unless asked otherwise: what every display and viewer shows.
pub const DEFAULT_DEPTH: u8 = 8;

/// A tone-mapped picture before quantisation.
#[derive(Clone, Debug)]
pub struct Tonemapped {
    /// Display-linear values, 0..1 (1 is the display's white), or already encoded values where
    /// `encoding` is [`Encoding::Linear`].
    pub image: Radiance,
    /// The encoding the values still need ([`Encoding::Linear`]: none).
    pub encoding: Encoding,
    /// The operator's report.
    pub report: Report,
}

impl Tonemapped {
    /// The picture at `depth` bits (8 or 16), encoded and quantised.
    pub fn encode(&self, depth: u8) -> Result<CodeImage, TonemapError> {
        let (w, h, c) = (
            self.image.width(),
            self.image.height(),
            self.image.channels(),
        );
        let data = match depth {
            8 => CodeData::U8(encode_u8(&self.image, self.encoding)),
            16 => CodeData::U16(encode_u16(&self.image, self.encoding)),
            _ => return Err(TonemapError::Depth(depth)),
        };
        CodeImage::new(w, h, c, depth, data).map_err(|e| TonemapError::Picture(e.to_string()))
    }
}

/// Why tone mapping was refused.
#[derive(Debug, thiserror::Error, PartialEq)]
#[non_exhaustive]
pub enum TonemapError {
    /// A parameter outside its documented range ([`ParamError::name`] is the
    /// [`ToneOptions`] field where the options set it).
    #[error(transparent)]
    Param(#[from] ParamError),
    /// An option given for an operator that does not use it.
    #[error("{option} does not apply to the {operator} operator (only to {applies_to})")]
    NotApplicable {
        /// The option ([`ToneOptions`] field name, or `display`).
        option: &'static str,
        /// The operator in force.
        operator: OperatorKind,
        /// The operators it applies to.
        applies_to: String,
    },
    /// CLAHE refused the image.
    #[error(transparent)]
    Clahe(#[from] ClaheError),
    /// A picture depth other than 8 or 16.
    #[error("the picture depth is 8 or 16, not {0}")]
    Depth(u8),
    /// The picture could not be built.
    #[error("{0}")]
    Picture(String),
}

/// Tone maps `img` with `op`. `display` is the encoding the picture is meant for (`None`: the
/// operator's own — sRGB, or Drago's Rec. 709-like curve); for CLAHE it replaces
/// [`ClaheTonemapParams::display`]. Retina and the gamma operator encode their own output
/// ([`Operator::encodes_itself`]) and refuse one.
pub fn tonemap(
    img: &Radiance,
    op: &Operator,
    display: Option<Encoding>,
) -> Result<Tonemapped, TonemapError> {
    op.validate()?;
    if let Some(e) = display {
        if op.encodes_itself() {
            return Err(TonemapError::NotApplicable {
                option: "display",
                operator: op.kind(),
                applies_to: "operators without their own output curve".into(),
            });
        }
        e.validate()?;
    }
    let enc = display.unwrap_or(Encoding::Srgb);
    let done = |image, report| Tonemapped {
        image,
        encoding: enc,
        report,
    };
    Ok(match op {
        Operator::Reinhard(p) => {
            let (m, r) = reinhard_global(img, p);
            done(m, Report::Reinhard(r))
        }
        Operator::ReinhardLocal(p) => {
            let (m, r) = reinhard_local(img, p);
            done(m, Report::ReinhardLocal(r))
        }
        Operator::Devlin(p) => {
            let (m, r) = reinhard_devlin(img, p);
            done(m, Report::Devlin(r))
        }
        Operator::Drago(p) => {
            let (mut m, r) = drago(img, p);
            match display {
                Some(_) => done(m, Report::Drago(r)),
                None => {
                    drago_gamma_in_place(&mut m);
                    Tonemapped {
                        image: m,
                        encoding: Encoding::Linear,
                        report: Report::Drago(r),
                    }
                }
            }
        }
        Operator::Mantiuk(p) => {
            let (m, r) = mantiuk06(img, p);
            done(m, Report::Mantiuk(r))
        }
        Operator::Retina(p) => {
            let (m, r) = retina(img, p);
            Tonemapped {
                image: m,
                encoding: Encoding::Linear,
                report: Report::Retina(r),
            }
        }
        Operator::Clahe(p, t) => {
            let enc = display.unwrap_or(t.display);
            let t = ClaheTonemapParams {
                display: enc,
                ..t.clone()
            };
            let (m, r) = clahe_tonemap(img, p, &t)?;
            Tonemapped {
                image: m,
                encoding: enc,
                report: Report::Clahe(r),
            }
        }
        Operator::Exposure(p) => {
            let (m, r) = exposure(img, p);
            done(m, Report::Exposure(r))
        }
        Operator::Gamma(p) => Tonemapped {
            image: gamma_minmax(img, p.gamma),
            encoding: Encoding::Linear,
            report: Report::Gamma,
        },
    })
}

/// Options as a front end takes them, one flat set for every operator: each one left `None`
/// (or `false`) keeps the chosen operator's default, and [`ToneOptions::resolve`] refuses one
/// the operator does not use.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct ToneOptions {
    /// Reinhard (global, local): key a.
    pub key: Option<f32>,
    /// Reinhard: key chosen from the image.
    pub auto_key: bool,
    /// Reinhard: white point in scaled luminance.
    pub white: Option<f32>,
    /// Reinhard: white point chosen from the image's dynamic range.
    pub auto_white: bool,
    /// Reinhard local: sharpening φ.
    pub phi: Option<f32>,
    /// Reinhard local: scale-selection threshold ε.
    pub epsilon: Option<f32>,
    /// Devlin: intensity f = e^-intensity.
    pub intensity: Option<f32>,
    /// Devlin: light adaptation.
    pub light_adapt: Option<f32>,
    /// Devlin: chromatic adaptation.
    pub color_adapt: Option<f32>,
    /// Devlin: contrast m; Mantiuk: the mapping or equalisation factor.
    pub contrast: Option<f32>,
    /// Mantiuk: contrast equalisation instead of mapping.
    pub equalize: bool,
    /// Drago: bias b.
    pub bias: Option<f32>,
    /// Colour saturation s (Drago, Mantiuk, retina, CLAHE).
    pub saturation: Option<f32>,
    /// Retina: lower luminance quantile clipped before the stretch.
    pub clip_low: Option<f64>,
    /// Retina: upper luminance quantile clipped before the stretch.
    pub clip_high: Option<f64>,
    /// CLAHE: clip limit.
    pub clip_limit: Option<f64>,
    /// CLAHE: tile grid, columns × rows.
    pub tiles: Option<(usize, usize)>,
    /// Exposure: stops.
    pub ev: Option<f32>,
    /// Exposure: meter the log-average to 18 % grey first.
    pub auto_exposure: bool,
    /// Devlin, Drago: OpenCV's normalisation instead of the paper's.
    pub opencv: bool,
    /// A power-law display gamma instead of sRGB; retina's post-processing gamma; the gamma
    /// operator's γ.
    pub gamma: Option<f32>,
}

impl ToneOptions {
    /// The options that are set, each with the operators that use it (`gamma` applies to all
    /// and is not listed).
    fn given(&self) -> Vec<(&'static str, &'static [OperatorKind])> {
        use OperatorKind::*;
        const REINHARD: &[OperatorKind] = &[Reinhard, ReinhardLocal];
        let set: [(&str, bool, &[OperatorKind]); 20] = [
            ("key", self.key.is_some(), REINHARD),
            ("auto_key", self.auto_key, REINHARD),
            ("white", self.white.is_some(), REINHARD),
            ("auto_white", self.auto_white, REINHARD),
            ("phi", self.phi.is_some(), &[ReinhardLocal]),
            ("epsilon", self.epsilon.is_some(), &[ReinhardLocal]),
            ("intensity", self.intensity.is_some(), &[Devlin]),
            ("light_adapt", self.light_adapt.is_some(), &[Devlin]),
            ("color_adapt", self.color_adapt.is_some(), &[Devlin]),
            ("contrast", self.contrast.is_some(), &[Devlin, Mantiuk]),
            ("equalize", self.equalize, &[Mantiuk]),
            ("bias", self.bias.is_some(), &[Drago]),
            (
                "saturation",
                self.saturation.is_some(),
                &[Drago, Mantiuk, Retina, Clahe],
            ),
            ("clip_low", self.clip_low.is_some(), &[Retina]),
            ("clip_high", self.clip_high.is_some(), &[Retina]),
            ("clip_limit", self.clip_limit.is_some(), &[Clahe]),
            ("tiles", self.tiles.is_some(), &[Clahe]),
            ("ev", self.ev.is_some(), &[Exposure]),
            ("auto_exposure", self.auto_exposure, &[Exposure]),
            ("opencv", self.opencv, &[Devlin, Drago]),
        ];
        set.into_iter()
            .filter(|s| s.1)
            .map(|(name, _, users)| (name, users))
            .collect()
    }

    /// The operator `kind` with these options laid over its defaults, and the display encoding
    /// they ask for (`None`: the operator's own), every value checked against its documented
    /// range; an option `kind` does not use is [`TonemapError::NotApplicable`].
    pub fn resolve(
        &self,
        kind: OperatorKind,
    ) -> Result<(Operator, Option<Encoding>), TonemapError> {
        for (option, users) in self.given() {
            if !users.contains(&kind) {
                let names: Vec<_> = users.iter().map(|k| k.name()).collect();
                return Err(TonemapError::NotApplicable {
                    option,
                    operator: kind,
                    applies_to: names.join(", "),
                });
            }
        }
        let saturation = self.saturation;
        let mut op = Operator::new(kind);
        match &mut op {
            Operator::Reinhard(p) => {
                set(&mut p.key, self.key);
                p.white = self.white;
                p.auto_key = self.auto_key;
                p.auto_white = self.auto_white;
            }
            Operator::ReinhardLocal(p) => {
                set(&mut p.key, self.key);
                p.white = self.white;
                p.auto_key = self.auto_key;
                p.auto_white = self.auto_white;
                set(&mut p.phi, self.phi);
                set(&mut p.epsilon, self.epsilon);
            }
            Operator::Devlin(p) => {
                set(&mut p.intensity, self.intensity);
                set(&mut p.light_adapt, self.light_adapt);
                set(&mut p.color_adapt, self.color_adapt);
                p.contrast = self.contrast;
                if self.opencv {
                    p.mode = DevlinMode::OpenCv;
                }
            }
            Operator::Drago(p) => {
                set(&mut p.bias, self.bias);
                set(&mut p.saturation, saturation);
                if self.opencv {
                    p.mode = DragoMode::OpenCv;
                }
            }
            Operator::Mantiuk(p) => {
                if self.equalize {
                    p.processing = ContrastProcessing::Equalization {
                        factor: self.contrast.unwrap_or(1.0),
                    };
                } else if let (Some(factor), ContrastProcessing::Mapping { .. }) =
                    (self.contrast, p.processing)
                {
                    p.processing = ContrastProcessing::Mapping { factor };
                }
                set(&mut p.saturation, saturation);
            }
            Operator::Retina(p) => {
                set(&mut p.gamma, self.gamma);
                set(&mut p.t_low, self.clip_low);
                set(&mut p.t_high, self.clip_high);
                set(&mut p.saturation, saturation);
            }
            Operator::Clahe(p, t) => {
                set(&mut p.clip_limit, self.clip_limit);
                set(&mut p.tiles, self.tiles);
                set(&mut t.saturation, saturation);
            }
            Operator::Exposure(p) => {
                set(&mut p.ev, self.ev);
                if self.auto_exposure {
                    p.metering = Metering::LogAverage;
                }
            }
            Operator::Gamma(p) => set(&mut p.gamma, self.gamma),
        }
        let display = match op.encodes_itself() {
            true => None,
            false => self.gamma.map(Encoding::Gamma),
        };
        if let Some(e) = display {
            e.validate().map_err(named_as_options)?;
        }
        op.validate().map_err(named_as_options)?;
        Ok((op, display))
    }
}

fn set<T>(field: &mut T, value: Option<T>) {
    if let Some(v) = value {
        *field = v;
    }
}

/// A parameter's error named by the option that sets it.
fn named_as_options(mut e: ParamError) -> ParamError {
    e.name = match e.name {
        "t_low" | "t_low, t_high" => "clip_low",
        "t_high" => "clip_high",
        n => n,
    };
    e
}

#[cfg(test)]
mod tests {
    use super::*;

    fn ramp() -> Radiance {
        let data: Vec<f32> = (0..64 * 48 * 3).map(|i| 1e-3 * (1.0 + i as f32)).collect();
        Radiance::from_vec(64, 48, 3, data).unwrap()
    }

    #[test]
    fn names_round_trip_and_defaults_are_the_operators() {
        for &k in OperatorKind::ALL {
            assert_eq!(k.name().parse::<OperatorKind>(), Ok(k));
            let (op, display) = ToneOptions::default().resolve(k).unwrap();
            assert_eq!(op, Operator::new(k));
            assert_eq!(op.kind(), k);
            assert_eq!(display, None);
        }
    }

    #[test]
    fn an_option_of_another_operator_is_refused() {
        let o = ToneOptions {
            phi: Some(4.0),
            ..Default::default()
        };
        let e = o.resolve(OperatorKind::Reinhard).unwrap_err();
        assert_eq!(
            e,
            TonemapError::NotApplicable {
                option: "phi",
                operator: OperatorKind::Reinhard,
                applies_to: "reinhard-local".into()
            }
        );
        let o = ToneOptions {
            saturation: Some(0.5),
            ..Default::default()
        };
        assert!(o.resolve(OperatorKind::Exposure).is_err());
        assert!(o.resolve(OperatorKind::Mantiuk).is_ok());
    }

    #[test]
    fn an_out_of_range_value_is_named_by_its_option() {
        let o = ToneOptions {
            clip_low: Some(0.9999),
            ..Default::default()
        };
        match o.resolve(OperatorKind::Retina) {
            Err(TonemapError::Param(e)) => assert_eq!(e.name, "clip_low"),
            other => panic!("{other:?}"),
        }
    }

    #[test]
    fn the_entry_matches_the_operators_own_functions() {
        let img = ramp();
        let t = tonemap(&img, &Operator::new(OperatorKind::Reinhard), None).unwrap();
        assert_eq!(t.encoding, Encoding::Srgb);
        assert_eq!(t.image, reinhard_global(&img, &Default::default()).0);
        // Drago without a display brings its own curve; with one it is left linear.
        let d = tonemap(&img, &Operator::new(OperatorKind::Drago), None).unwrap();
        let mut own = drago(&img, &Default::default()).0;
        drago_gamma_in_place(&mut own);
        assert_eq!((d.image, d.encoding), (own, Encoding::Linear));
        let g = Some(Encoding::Gamma(2.0));
        let d = tonemap(&img, &Operator::new(OperatorKind::Drago), g).unwrap();
        assert_eq!(d.encoding, Encoding::Gamma(2.0));
        // Retina encodes itself: a display encoding is refused, not ignored.
        assert!(tonemap(&img, &Operator::new(OperatorKind::Retina), g).is_err());
        assert_eq!(t.encode(8).unwrap().width(), 64);
        assert!(t.encode(12).is_err());
    }
}
