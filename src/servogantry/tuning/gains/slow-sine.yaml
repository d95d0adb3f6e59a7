format: servogantry-gains
version: 1
servogantry_version: 0.1.0
created: '2026-12-23T17:13:50+00:00'
scenario:
  name: slow-sine
  sha256: bb19495559f281171867676470b0fdcfeac5c558d106b48cb18a831c38745859
budget:
  rms_u: 0.05635930053057611
  tv_u: 142.60585376132235
  max_sensitivity_db: 6.0
procedure: servogantry.tuning.tuner
controllers:
  pid:
    gains:
      kp: 617983.8909617933
      ki: 420883772.43092215
      kd: 1179.4579514720056
    metrics:
      rms_error: 2.519354997949611e-08
      max_error: 5.343348237012407e-08
      mean_abs_error: 2.189428558580821e-08
      rms_error_steady: 2.513642746711779e-08
      max_error_steady: 5.343348237012407e-08
      rms_u: 0.054690327223733105
      u_total_variation_per_s: 137.57846181243775
      sensitivity_peak_db: 5.5350551254570854
    feasible: true
    evaluations: 60
  smc:
    gains:
      lam: 591.4857776438836
      k1: 355.1155827662634
      phi: 0.010237178205836878
    metrics:
      rms_error: 1.1180351960567526e-06
      max_error: 1.934327284917604e-06
      mean_abs_error: 1.0065787224994078e-06
      rms_error_steady: 1.1312280787420604e-06
      max_error_steady: 1.8108895017857736e-06
      rms_u: 0.04784279911529287
      u_total_variation_per_s: 141.6573600913627
      sensitivity_peak_db: 1.298102104887996
    feasible: true
    evaluations: 60
  asmc:
    gains:
      surface: first-order
      compensation: desired
      lam: 265.97918150541193
      k1: 530.7600250136131
      phi: 0.0015617442776741286
    metrics:
      rms_error: 2.0366768428220298e-08
      max_error: 7.058630957065203e-08
      mean_abs_error: 1.6189633250103342e-08
      rms_error_steady: 2.0378616025661783e-08
      max_error_steady: 6.737077106048529e-08
      rms_u: 0.051839002472351695
      u_total_variation_per_s: 100.0873589288589
      sensitivity_peak_db: 5.350169077524038
    feasible: true
    evaluations: 240
  asmc-integral:
    gains:
      lam: 90.60533553989873
      k1: 545.5568878665551
      phi: 0.0008566008396537441
    metrics:
      rms_error: 2.1492621089857792e-08
      max_error: 6.439097307669962e-08
      mean_abs_error: 1.680842637826951e-08
      rms_error_steady: 2.1459082400042382e-08
      max_error_steady: 6.439097307669962e-08
      rms_u: 0.05158289499010494
      u_total_variation_per_s: 96.44123843272747
      sensitivity_peak_db: 2.5452192209199724
    feasible: true
    evaluations: 60
