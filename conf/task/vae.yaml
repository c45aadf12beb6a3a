# The shape VAE: reconstruct object images; nothing labelled. Lower loss (nats per image) is better.
name: vae
monitor: val/loss
mode: min
