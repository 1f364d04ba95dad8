# The simulated video benchmark (meva.video); lands with the video issue.
name: synthetic
