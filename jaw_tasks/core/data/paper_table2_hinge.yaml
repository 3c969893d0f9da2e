# Stavness, Hannam, Lloyd, Fels (2010), Table 2: hinge movements of the hemimandibulectomy model.
# Activation in % of maximum; force in N (includes the passive part). Muscles the paper did not
# report are absent. Columns: the start posture of REST->OPEN, its peak, the end posture (OPEN),
# the peak of OPEN->CLOSE and its end posture (CLOSE).
source: Stavness et al. 2010, Table 2 (hinge movements)
columns: [REST, peak_rest_to_open, OPEN, peak_open_to_close, CLOSE]
activation_pct:
  RPT: [2.3, 11.2, 0.2, 64.9, 40.2]
  RSM: [0.0, 0.0, 0.0, 0.0, 0.0]
  RDM: [0.0, 0.0, 0.0, 7.4, 2.7]
  RMP: [0.1, 1.1, 0.1, 1.1, 0.0]
  RSP: [0.7, 8.6, 4.6, 14.8, 8.7]
  RIP: [1.2, 6.1, 0.0, 38.1, 23.9]
  RDI: [1.5, 20.2, 11.7, 23.1, 6.7]
  RMY: [0.4, 4.2, 3.4, 3.4, 0.0]
force_N:
  RPT: [1.8, 7.9, 0.3, 49.0, 30.4]
  RSM: [0.6, 1.3, 1.3, 1.3, 0.0]
  RDM: [0.2, 0.3, 0.3, 5.8, 2.2]
  RMP: [0.9, 1.9, 1.0, 2.0, 0.0]
  RSP: [0.2, 2.5, 1.3, 4.3, 2.5]
  RIP: [0.8, 4.1, 0.0, 25.5, 16.0]
  RDI: [0.3, 2.5, 1.0, 5.5, 2.7]
  RMY: [0.1, 0.7, 0.5, 0.5, 0.0]
