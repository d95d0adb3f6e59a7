format: servogantry-gains
version: 1
servogantry_version: 0.1.0
created: '2026-12-16T19:33:19+00:00'
scenario:
  name: slow-sine
  sha256: 0d2cd0e486cdf3b4cd07aaad2889117673f0cbb7cf0f476bd3e985261a916b27
budget:
  rms_u: 0.056363248175976356
  tv_u: 142.157403711575
procedure: servogantry.tuning.tuner
controllers:
  pid:
    gains:
      kp: 431207.82510727557
      ki: 274246617.35541403
      kd: 618.8370733405718
    metrics:
      rms_error: 2.4882526564415524e-08
      max_error: 7.110213309481269e-08
      mean_abs_error: 2.1583434028910887e-08
      rms_error_steady: 2.4899942905705744e-08
      max_error_steady: 7.110213309481269e-08
      rms_u: 0.050650543700413636
      u_total_variation_per_s: 63.71815724672215
    feasible: true
    evaluations: 60
  smc:
    gains:
      lam: 583.6832166465949
      k1: 372.68052320235597
      phi: 0.010691853265543123
    metrics:
      rms_error: 1.116086031532327e-06
      max_error: 1.9329485891354106e-06
      mean_abs_error: 1.0048914700520365e-06
      rms_error_steady: 1.129129464857252e-06
      max_error_steady: 1.8062316812456275e-06
      rms_u: 0.04787147267056808
      u_total_variation_per_s: 141.43270021112735
    feasible: true
    evaluations: 60
  asmc:
    gains:
      surface: first-order
      compensation: desired
      lam: 245.92035175224453
      k1: 358.21529759416825
      phi: 0.0009608130406176974
    metrics:
      rms_error: 2.0652526337719855e-08
      max_error: 7.285606200737749e-08
      mean_abs_error: 1.6529914208649032e-08
      rms_error_steady: 2.0684170866346056e-08
      max_error_steady: 7.285606200737749e-08
      rms_u: 0.050708056083394445
      u_total_variation_per_s: 74.7309552269354
    feasible: true
    evaluations: 240
  asmc-integral:
    gains:
      lam: 115.27783565056522
      k1: 598.4276087760842
      phi: 0.0007443951846472422
    metrics:
      rms_error: 2.1575591383039568e-08
      max_error: 6.399814332486538e-08
      mean_abs_error: 1.662273843195755e-08
      rms_error_steady: 2.1503645320404117e-08
      max_error_steady: 6.259818205592325e-08
      rms_u: 0.05234456973638429
      u_total_variation_per_s: 111.7151750469747
    feasible: true
    evaluations: 60
