# Intercanthal width (endocanthion to endocanthion), millimetres: mean and standard deviation.
# Source: meta-analysis of 22,638 people, Bouhadana et al. 2022 (see docs/landmarks.md).
# facecap derives mm per mesh unit from the measured width between the inner eye corners and
# the mean of the chosen population; `default_population` is used when none is chosen.
default_population: international
intercanthal_width_mm:
  # Unweighted mean of the six population means below; sd combines the spread of those means
  # with the typical within-population sd.
  international: {mean: 33.8, sd: 3.5}
  white: {mean: 31.4, sd: 2.5}
  middle_eastern: {mean: 31.2, sd: 1.5}
  hispanic: {mean: 32.3, sd: 2.0}
  southeast_asian: {mean: 32.8, sd: 2.0}
  asian: {mean: 36.4, sd: 1.6}
  african: {mean: 38.5, sd: 3.2}
