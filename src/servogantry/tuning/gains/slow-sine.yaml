format: servogantry-gains
version: 1
servogantry_version: 0.1.0
created: '2026-12-23T14:10:54+00:00'
scenario:
  name: slow-sine
  sha256: bb19495559f281171867676470b0fdcfeac5c558d106b48cb18a831c38745859
budget:
  rms_u: 0.05635930053057611
  tv_u: 142.60585376132235
procedure: servogantry.tuning.tuner
controllers:
  pid:
    gains:
      kp: 478178.3592520208
      ki: 265629089.5476882
      kd: 520.7524775057198
    metrics:
      rms_error: 2.5036566351317362e-08
      max_error: 7.115443060515795e-08
      mean_abs_error: 2.1483377574026667e-08
      rms_error_steady: 2.4929880773024582e-08
      max_error_steady: 7.115443060515795e-08
      rms_u: 0.05030945541237745
      u_total_variation_per_s: 55.55203470691454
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
    feasible: true
    evaluations: 60
  asmc:
    gains:
      surface: first-order
      compensation: desired
      lam: 256.8670502430749
      k1: 298.91541446155765
      phi: 0.0009793620856662108
    metrics:
      rms_error: 2.093368641547574e-08
      max_error: 7.45023102289403e-08
      mean_abs_error: 1.653299868406031e-08
      rms_error_steady: 2.0778818841062806e-08
      max_error_steady: 7.277851127352054e-08
      rms_u: 0.05046810811788223
      u_total_variation_per_s: 68.3065136015839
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
    feasible: true
    evaluations: 60
