format: servogantry-gains
version: 1
servogantry_version: 0.1.0
created: '2026-12-25T05:58:31+00:00'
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
      sensitivity_peak_db: 5.527706542065875
    feasible: true
    status: OK
    reasons: []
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
      sensitivity_peak_db: 1.2625205208563508
    feasible: true
    status: OK
    reasons: []
    evaluations: 60
  asmc:
    gains:
      lam: 178.78837506953866
      k1: 245.9174386566999
      phi: 0.00098800585091091
    metrics:
      rms_error: 2.2296200345420808e-08
      max_error: 9.229018263238624e-08
      mean_abs_error: 1.76449851139465e-08
      rms_error_steady: 2.2242848676239425e-08
      max_error_steady: 7.779734222758019e-08
      rms_u: 0.049309195224697525
      u_total_variation_per_s: 26.587775630325716
      sensitivity_peak_db: 5.440505767950773
    feasible: true
    status: OK
    reasons: []
    evaluations: 60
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
      sensitivity_peak_db: 2.488956126275556
    feasible: true
    status: OK
    reasons: []
    evaluations: 60
