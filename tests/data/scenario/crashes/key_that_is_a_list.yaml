duration: 1
T: 0.01
mission:
  - {t: 0, position: [0, 0, -5]}
? [a, b]
: 1
