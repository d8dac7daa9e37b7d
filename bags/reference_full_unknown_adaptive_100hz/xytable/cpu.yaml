controller: 0.68
emulator: 0.82
recorder: 1.12
trajectory: 0.44
