"""Plausible ranges of the parameter tables: what this model can simulate meaningfully.

Validation constants, not physics: a table's rules say what a value may be (e.g. > 0); these bounds say
what the model can simulate, each with its reason. A value outside them is a typo or a different kind of
vehicle, and is rejected at load with the range.
"""
from __future__ import annotations

import re
from typing import Mapping

#: The paper's swarm (sec. 4): four I-AUVs at the object's corners g1-g4. The thrust-margin check and
#: the bound of ``usbl_vehicle`` refer to it (more vehicles only raise the margin; fewer are a
#: scenario's choice, checked against ``usbl_vehicle`` when the run is set up).
N_PAPER_VEHICLES = 4
#: Largest water current component [m/s]: the strongest tidal streams reach about 3 m/s, far above
#: what an I-AUV can hold station in (about 1 m/s).
MAX_CURRENT_MPS = 3.0
#: Heave thrust capacity of the swarm over the static vertical load it must hold (object weight in
#: water plus each I-AUV's net weight): below this the vehicles cannot hold the object with 10 % of
#: their thrust left for control.
MIN_THRUST_MARGIN = 1.1

_VEHICLE_DIM = (0.05, 20.0, "an I-AUV hull between 5 cm and 20 m")
_GAIN_CAP = 1e7
#: file -> symbol (or regular expression over symbols) -> (low, high, reason), in the file's unit.
BOUNDS: Mapping[str, Mapping[str, tuple[float, float, str]]] = {
    "table5_vehicle.csv": {
        "mass": (1.0, 10000.0, "I-AUVs from a 1 kg micro vehicle to a 10 t work-class vehicle"),
        "length": _VEHICLE_DIM, "breadth": _VEHICLE_DIM, "height": _VEHICLE_DIM,
        "dof": (6.0, 6.0, "the vehicles are 6-DOF rigid bodies in this model"),
    },
    "table7_arm.csv": {
        r"d_[1357]": (0.01, 5.0, "arm links between 1 cm and 5 m"),
        "d_l": (0.01, 1.0, "link diameters between 1 cm and 1 m"),
        "m_l": (0.01, 1000.0, "link masses between 10 g and 1 t"),
    },
    "table8_object.csv": {
        r"length|breadth|height": (0.01, 100.0, "an object between 1 cm and 100 m"),
    },
    "object_mass_properties.csv": {
        "box_density_ratio": (0.5, 8.0, "a closed box between half the density of water (a float) and solid "
                                        "steel (7.85 times water)"),
        "frame_member_diameter": (0.005, 2.0, "frame tubes between 5 mm and 2 m across"),
        "frame_member_wall": (0.0005, 0.2, "tube walls between 0.5 mm and 20 cm (the wall must also fit "
                                           "inside the radius, checked with the construction)"),
        "frame_material_density": (500.0, 20000.0, "structural materials from timber (about 500 kg/m^3) to "
                                                   "tungsten alloys (about 19 000 kg/m^3)"),
        "frame_member_Cd": (0.0, 10.0, "drag coefficients of bluff bodies are of order 1; 10 is already extreme"),
        "frame_member_CA": (0.0, 10.0, "added-mass coefficients of cylinders and boxes are of order 1 "
                                       "(DNV-RP-H103 App. A); 10 is already extreme"),
    },
    "environment.csv": {
        "rho_w": (990.0, 1100.0, "fresh water (998 kg/m^3) to dense brine; sea water is 1020-1030 kg/m^3"),
        "g": (9.7, 9.9, "gravity at the Earth's surface is 9.78-9.83 m/s^2"),
        r"current_[xyz]": (-MAX_CURRENT_MPS, MAX_CURRENT_MPS,
                           "the strongest tidal streams reach about 3 m/s (MAX_CURRENT_MPS)"),
    },
    "vehicle_mass_properties.csv": {
        r"r_[GB]_[xyz]": (-10.0, 10.0, "points inside a hull of at most 20 m"),
        "trim_ratio": (0.5, 2.0, "buoyancy over weight of a working I-AUV is close to 1; outside 0.5-2 the "
                                 "vehicle is a float or an anchor"),
    },
    "link_mass_properties.csv": {
        "even_link_length": (0.01, 5.0, "arm links between 1 cm and 5 m"),
        "link_cg_offset": (-5.0, 5.0, "an offset within a link of at most 5 m"),
    },
    "thrusters.csv": {
        r"T\d+_max": (1.0, 10000.0, "thrusters between 1 N and 10 kN"),
        r"T\d+_tau": (0.001, 10.0, "thrust time constants between 1 ms and 10 s"),
        r"T\d+_[xyz]": (-20.0, 20.0, "thrusters on a hull of at most 20 m"),
    },
    "hydrodynamics.csv": {
        r".*_Cd_.*": (0.0, 10.0, "drag coefficients of bluff bodies are of order 1; 10 is already extreme"),
        "linear_damping_time_constant": (0.1, 1.0e5, "a time constant between 0.1 s and about a day"),
    },
    "joint_servo.csv": {
        "stiffness": (1.0, _GAIN_CAP, "a servo gain between 1 and 1e7 N m/rad"),
        "damping": (0.0, _GAIN_CAP, "a servo gain of at most 1e7 N m s/rad"),
    },
    "simulation.csv": {
        "step": (1e-5, 1.0, "a solver step between 10 us and 1 s (it must also divide the control period)"),
        "spectral_radius": (0.0, 1.0, "generalized-alpha is defined for 0 <= rho_inf <= 1"),
        "settle_time": (0.0, 600.0, "a settling time of at most 10 minutes before the run"),
        "stepcheck_step": (1e-5, 1.0, "a solver step between 10 us and 1 s"),
        "stepcheck_spectral_radius": (0.0, 1.0, "generalized-alpha is defined for 0 <= rho_inf <= 1"),
    },
    "control.csv": {
        "dt": (0.001, 10.0, "a control period between 1 ms and 10 s (paper sec. 2.2: 0.1 s)"),
        "setpoint_weight": (0.0, 1.0, "a set-point weight b in (0, 1]"),
        "weight_compensation": (0.0, 2.0, "a fraction of the object's weight in water; 2 is already a "
                                          "doubled feed-forward"),
        r"k[pid]_.*": (0.0, _GAIN_CAP, "gains above 1e7 are typos at this model's masses and inertias"),
    },
    # every row of network.csv has a range (a test checks it); the same ranges hold for the profiles
    # of params/network_profiles/
    "network.csv": {
        "usbl_vehicle": (1.0, float(N_PAPER_VEHICLES), "1-based number of one of the 4 corner vehicles (present "
                         "in every layout of 4 or more vehicles)"),
        "sound_speed": (1400.0, 1600.0, "sound in sea water travels at 1450-1550 m/s"),
        "packet_loss": (0.0, 0.999, "a probability below 1 (1 would cut every link)"),
        r".*_period": (0.01, 3600.0, "message periods between 10 ms and 1 h"),
        r".*_offset": (0.0, 3600.0, "first messages within the first hour"),
        "bit_rate": (1.0, 1.0e9, "a bit rate between 1 bit/s and 1 Gbit/s"),
        "processing_delay": (0.0, 60.0, "a modem delay of at most a minute"),
        "float_bytes": (4.0, 8.0, "numbers are encoded as float32 (4) or float64 (8)"),
        r".*_bytes": (1.0, 1024.0, "acoustic modem frames carry tens of bytes to about 1 kB; a larger header "
                                   "or message would not fit one frame"),
        "half_duplex": (0.0, 1.0, "a switch: 1 half duplex (the modems' mode), 0 the ideal full-duplex channel"),
        "max_range": (1.0, 10000.0, "acoustic modems reach from metres to about 10 km (the EvoLogics S2CR 18/34 "
                                    "3.5 km)"),
        "range_margin": (0.0, 10000.0, "a margin within the longest modem range, 10 km"),
        "preamble_time": (0.0, 2.0, "acoustic modem preambles last milliseconds to a few hundred ms; 2 s would be "
                                    "longer than a whole message at these bit rates"),
        "acquisition_time": (0.0, 2.0, "a receiver locks in milliseconds to a few hundred ms"),
        "stamp_resolution": (0.0, 1.0, "a header time stamp counts ms or finer; 1 s would blur every delay"),
        "sync_coverage": (0.1, 10.0, "a coverage factor of 0.1 to 10 standard deviations"),
    },
    # every row of sensors.csv has a range (a test checks it); noise figures span from ideal (0) to a few
    # times the worst device of their class, so a study may scale them up but a typo (a noise of 1e6) stops
    "sensors.csv": {
        "usbl_sigma_range_rel": (0.0, 0.1, "USBL slant-range accuracy is 0.1-1 % of range (EvoLogics USBL "
                                           "datasheet: better than 0.1 %); 10 % is ten times the worst"),
        "usbl_sigma_range_min": (0.0, 5.0, "a floor on the range noise of centimetres to decimetres; 5 m is a tenth "
                                           "of the modems' 50 m working range"),
        r"usbl_sigma_(bearing|elevation)": (0.0, 0.2, "USBL bearing accuracy is 0.1-1 deg (0.002-0.02 rad); 0.2 rad "
                                                      "(11 deg) is ten times the worst"),
        "gps_sigma": (0.0, 50.0, "RTK fixes are accurate to centimetres, standalone GNSS to 1-5 m; 50 m is ten "
                                 "times a poor standalone fix"),
        "gps_corr_time": (0.0, 3600.0, "GNSS position errors decorrelate over tens of seconds (multipath) to tens of "
                                      "minutes (atmosphere, orbits); an hour is longer than any mission here"),
        "modem_sigma_range": (0.0, 10.0, "acoustic time-of-flight ranging is accurate to 0.01-0.1 m; 10 m is a fifth "
                                         "of the working range"),
        "acc_noise_density": (0.0, 0.05, "accelerometer noise densities run from 60 ug/sqrt(Hz) (Xsens MTi-300: "
                                         "5.9e-4) to about 4e-3 m/s^2/sqrt(Hz) for older MEMS units; 0.05 is ten "
                                         "times that"),
        "acc_bias_sigma": (0.0, 1.0, "accelerometer bias from 15 ug (MTi-300 in-run stability) to tens of mg for "
                                     "consumer MEMS; 1 m/s^2 (0.1 g) is beyond any working unit"),
        "gyro_noise_density": (0.0, 0.02, "gyro noise densities run from 0.01 deg/s/sqrt(Hz) (MTi-300: 1.7e-4 "
                                          "rad/s/sqrt(Hz)) to 0.1 deg/s/sqrt(Hz) for older MEMS (1.7e-3); 0.02 is "
                                          "ten times that"),
        "gyro_bias_sigma": (0.0, 0.2, "gyro bias from 10 deg/h (MTi-300, 4.8e-5 rad/s) to about 1 deg/s for "
                                      "consumer MEMS (0.017 rad/s); 0.2 rad/s is ten times that"),
        "mag_noise_sigma": (0.0, 10.0, "magnetometer noise is about 0.1 uT against an Earth field of 25-65 uT; "
                                       "10 uT would drown the heading"),
        r"H_d_[xyz]": (-100.0, 100.0, "hard-iron offsets of a vehicle's steel are of the order of the Earth field "
                                      "(25-65 uT); beyond 100 uT the magnetometer is mounted too close to it"),
        r"W_(11|22|33)": (0.5, 2.0, "soft-iron gains are within a few % of 1; outside 0.5-2 the field is "
                                    "distorted beyond calibration"),
        r"W_(12|13|21|23|31|32)": (-0.5, 0.5, "soft-iron cross-coupling of a few %; beyond +-0.5 the axes are no "
                                              "longer distinguishable"),
        r"H_N_[xyz]": (-70.0, 70.0, "the Earth's magnetic field is 25-65 uT in magnitude"),
        "mahony_kp": (0.0, 100.0, "proportional gains of the Mahony filter are 0.5-10 rad/s (ref. [41]); 100 rad/s "
                                  "trusts the accelerometer above any motion the vehicle makes"),
        "mahony_ki": (0.0, 10.0, "the bias-integral gain is a small fraction of kp"),
        r"mahony_w_(acc|mag)": (0.0, 10.0, "relative weights of the two vector measurements, of order 1"),
        "att_sigma_roll_pitch": (0.0, 10.0, "AHRS roll and pitch are accurate to 0.2-1 deg (MTi-300: 0.2 deg); 10 "
                                            "deg is ten times the worst"),
        "att_sigma_yaw": (0.0, 30.0, "AHRS heading is accurate to 1-3 deg (MTi-300: 1 deg); 30 deg is ten times "
                                     "the worst"),
        r"pressure_(bias|noise)_sigma": (0.0, 20000.0, "pressure transmitters are accurate to 0.01-0.1 % of full "
                                                       "scale (300 Pa for a 30 bar unit at 0.1 %); 20 kPa is 2 m "
                                                       "of water"),
        "p_atm": (50000.0, 200000.0, "atmospheric pressure at sea level is about 101 kPa"),
        "pressure_init_samples": (1.0, 10000.0, "readings averaged at start-up; 10000 at the sampling rate would "
                                                "outlast a run"),
        "echo_max_range": (0.01, 10000.0, "echosounder ranges up to 10 km"),
        "echo_min_range": (0.0, 100.0, "blanking distances are decimetres to metres (Imagenex 852: 0.5 m)"),
        "echo_beam_width": (0.0, 90.0, "echosounder beams are a few to tens of deg wide (Imagenex 852: 10 deg); a "
                                       "beam wider than 90 deg locates nothing"),
        "echo_sigma": (0.0, 10.0, "echo ranges resolve to centimetres (Imagenex 852: 20 mm); 10 m is a fifth of "
                                  "its 50 m range"),
        "echo_fov_half_angle": (0.0, 180.0, "a half angle of at most 180 deg (a full sphere)"),
        "encoder_resolution": (0.0, 0.1, "arm joint encoders have 12-20 bits (1.5e-3 to 6e-6 rad); 0.1 rad is a "
                                         "6-bit encoder"),
        "echo_scan_period": (0.0, 120.0, "mechanically scanned heads turn once in a few to 20 s; 0 is the "
                                         "fixed-cone model"),
        "echo_gate": (0.01, 100.0, "an association gate of at most 100 m, twice the echosounder's 50 m range"),
        "echo_max_tracks": (1.0, 1000.0, "an embedded tracker keeps tens of tracks; more than 1000 is a typo"),
        "echo_reject_margin": (0.0, 10.0, "a margin beyond the beam footprint of at most 10 m: wider would drop "
                               "every echo near the swarm"),
        "mag_cal_hard_iron_sigma": (0.0, 20.0, "a calibration leaves a fraction of a uT; 20 uT is a calibration "
                                               "that failed"),
        "mag_cal_soft_iron_sigma": (0.0, 0.5, "a calibration leaves soft-iron errors of < 1 %; 0.5 is a "
                                              "calibration that failed"),
        "clock_offset_sigma": (0.0, 1.0, "node clocks are synchronised to milliseconds before a dive; 1 s is longer "
                                         "than any TDMA slot (0.1-0.3 s)"),
        "clock_drift_sigma": (0.0, 1.0e-3, "crystal oscillators drift 1-100 ppm (1e-6 to 1e-4); 1e-3 is ten times "
                                           "the worst"),
        "nav_velocity_sigma0": (0.0, 5.0, "a station-keeping vehicle drifts at centimetres per second; 5 m/s is "
                                          "faster than these vehicles move"),
        r"mahony_acc_gate_(low|high)": (0.0, 1.0, "the specific force of a vehicle at sea deviates from g by a few "
                                                "per cent; a gate at 100 % of g never closes"),
        "mag_object_disturbance": (0.0, 50.0, "a steel structure a metre or two away disturbs a magnetometer by "
                                              "tenths to a few uT; 50 uT is the whole Earth field"),
        "mag_declination_error": (-10.0, 10.0, "global field models give the declination to about 0.5 deg; 10 deg is "
                                               "a chart decades out of date near a magnetic anomaly"),
        "gps_filter_accel_sigma": (0.0, 10.0, "a surface vessel accelerates at well under 1 m/s^2; 10 m/s^2 is "
                                              "already extreme"),
    },
}


def bound(file: str, symbol: str):
    """(low, high, reason) for ``symbol`` of ``file``, or None."""
    table = BOUNDS.get(file)
    if not table:
        return None
    if symbol in table:
        return table[symbol]
    for pattern, bound in table.items():
        if re.fullmatch(pattern, symbol):
            return bound
    return None
