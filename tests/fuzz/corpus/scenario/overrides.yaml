#set estimator.policy=inflate
#set anomalies[0].offset=[0.5, 0.5]
duration: 4
T: 0.01
seed: 3
mission:
  - {t: 0, position: [0, 0, 1]}
  - {t: 2, position: [1, 0, 1], psi: 0.1}
anomalies:
  - {sensor: gps, kind: drift, start: 1, end: 2, offset: [0.2, 0]}
  - {sensor: baro, kind: noise, start: 2.5, end: 3, variance: 0.01}
