format: servogantry-gains
version: 1
servogantry_version: 0.1.0
created: '2026-12-23T14:10:56+00:00'
scenario:
  name: point-to-point
  sha256: bdb3cf51daa8c4273a2c51d78d6b0efb3226ea8bc64d0ab114d1e5b716474ff6
budget:
  rms_u: 0.11068533529844056
  tv_u: 448.8375382588082
procedure: servogantry.tuning.tuner
controllers:
  pid:
    gains:
      kp: 5132743.410347869
      ki: 1870610272.6475887
      kd: 2056.102668255422
    metrics:
      rms_error: 2.6040079105818627e-08
      max_error: 1.515975682955112e-07
      mean_abs_error: 2.1433686910071867e-08
      rms_error_steady: 2.538180006229638e-08
      max_error_steady: 5.4011244800797996e-08
      rms_u: 0.10388817040441704
      u_total_variation_per_s: 215.43332925656463
    feasible: true
    evaluations: 60
  smc:
    gains:
      lam: 669.9223015479978
      k1: 480.661956796045
      phi: 0.014692234347421977
    metrics:
      rms_error: 1.5252795212122294e-06
      max_error: 2.37144637446271e-06
      mean_abs_error: 1.342497704800107e-06
      rms_error_steady: 1.1850734431319673e-06
      max_error_steady: 2.0515916266917315e-06
      rms_u: 0.10328475937302121
      u_total_variation_per_s: 442.54779564145196
    feasible: true
    evaluations: 60
  asmc:
    gains:
      surface: integral
      compensation: desired
      lam: 557.0064782578543
      k1: 2325.7528592306976
      phi: 0.0034783594299680936
    metrics:
      rms_error: 2.599424021839629e-08
      max_error: 7.780421843253671e-08
      mean_abs_error: 2.1887880181000395e-08
      rms_error_steady: 2.614543383420484e-08
      max_error_steady: 5.3871169411595124e-08
      rms_u: 0.11033368023760566
      u_total_variation_per_s: 325.6493752354321
    feasible: true
    evaluations: 240
  asmc-integral:
    gains:
      lam: 789.2011109857197
      k1: 1840.4235686631205
      phi: 0.00971930036207424
    metrics:
      rms_error: 2.6331891664406707e-08
      max_error: 7.25923857535643e-08
      mean_abs_error: 2.2335958460844698e-08
      rms_error_steady: 2.7475215747980642e-08
      max_error_steady: 5.580705037439794e-08
      rms_u: 0.1106682653713208
      u_total_variation_per_s: 368.01572947253123
    feasible: true
    evaluations: 60
