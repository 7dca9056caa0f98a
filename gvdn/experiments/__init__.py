"""Running, measuring and plotting experiments: configs, the training loop, metrics, the grid."""
