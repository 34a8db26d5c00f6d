// Domain randomisation for the renderer (training data for learned gate detectors): per frame, drawn
// from (seed, frame index), the gates' colours and patterns (plain, dark, checkered borders, printed
// banners), the sky, ground and its texture, the sun and exposure, extra sensor noise and blur, plus
// gate-like distractors (frames of other proportions, partial frames, banners) placed near the gates.
// Off by default: a renderer without it draws exactly the looks of RenderConfig::look.
#pragma once

namespace racetick::sim {

struct DomainRandomisation {
  bool enabled = false;
  /// Chance that a frame keeps its look's own gate colour (vq1 glowing orange, vq2 plain grey).
  double look_gate_colour_probability = 0.35;
  /// Chance of a checkered border / a banner printed on the top bar (of a gate's bars).
  double checkered_probability = 0.25;
  double banner_probability = 0.15;
  /// Chance that the sky and ground colours of the look are replaced by random ones.
  double palette_probability = 0.7;
  double ground_texture_probability = 0.8;  ///< ground tiles drawn (else a plain ground)
  double gain_min = 0.5, gain_max = 1.5;    ///< per-frame exposure gain, uniform
  double noise_sigma_max = 7.0;             ///< extra sensor noise, std dev uniform in [0, this]
  double blur_probability = 0.3;            ///< a Gaussian blur (lens / focus), sigma in [0.3, 1.1] px
  double motion_blur_probability = 0.2;     ///< motion blur from random body rates up to 6 rad/s
  int gate_like_distractors = 10;           ///< frames, partial frames and banners near the gates
};

}  // namespace racetick::sim
