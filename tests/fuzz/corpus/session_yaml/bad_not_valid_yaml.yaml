cameras: [a, b
calibration: {rig: 'x}
