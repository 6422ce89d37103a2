"""Image ⇄ board: calibration, cable tracing, grasp selection, synthetic overhead renderer."""
