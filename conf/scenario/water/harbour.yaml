# The turbid scenario's water (schema: duvio.config.WaterConfig): the ranges each window's draw
# comes from, [low, high]. Values that grow with turbidity are given at severity 1 and scaled by
# the severity; the light level is light ** severity. Formation model: duvio/formation.py.
defaults:
  - schema
  - _self_

# the medium (per window; its density map drifts from frame to frame)
altitude_m: [1.5, 2.5]        # camera above the seabed, m
beta: [0.2, 0.4]              # attenuation of the direct signal, 1/m (severity 1: the seabed barely visible)
backscatter_ratio: [1.0, 1.6] # backscatter coefficient / beta
veil: [0.5, 0.85]             # backscatter at infinite range
density_contrast: 0.5         # relative spread of the density map
density_drift: 0.01           # largest drift of the density map per frame, fraction of the image
# forward scattering: the share 1 - exp(-g beta d) of the direct signal spread by a wide PSF
forward_scatter: [0.3, 0.6]   # g
psf_width: [0.02, 0.05]       # the PSF's sigma, fraction of the image width
# the camera in low light: noise before an auto-gain that restores the clean mean brightness
light: [0.3, 0.7]
read_std: 0.01
shot_std: 0.02
max_gain: 16.0
# marine snow: persists within a window and drifts with a common current
snow_particles: 250           # per 512 x 256 frame
snow_speed: [0.002, 0.02]     # the current per frame, fraction of the image height
snow_spread: 0.3              # each particle's own velocity, relative to the current
snow_brightness: [0.2, 0.8]
