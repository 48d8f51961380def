"""More bad input, case by case (beside tests/test_bad_input.py, which is near its length): each case ends with
exit status 2, one line naming the key or file with the value and the allowed range, and nothing written."""

import pytest

import test_bad_input as bad
from test_bad_input import BASE, PLATE, case

ACTUATOR = '[[actuator]]\nat = 0.3'
SENSOR = '[[sensor]]\nat = 0.3'

CASES = [
    # -- numbers a TOML file can hold but a float cannot ---------------------------------------------------------
    # 10**400 written out: before, a numerical failure 'int too large to convert to float' (exit 1), no key
    case("span-integer-beyond-float", ["modes", "{study}"], ["blade.span = 99999", "400 characters",
                                                             "must be a finite number"],
         replace=[("span = 0.8", "span = " + "9" * 400)]),
    case("tension-negative-integer-beyond-float", ["modes", "{study}"], ["operation.tension = -9999", "finite"],
         replace=[("tension = 300.0", "tension = -" + "9" * 400)]),
    # more digits than Python converts: before, a traceback (ValueError: Exceeds the limit (4300 digits))
    case("toml-integer-of-5000-digits", ["modes", "{study}"], ["study.toml", "line 14", "an integer of 5000 digits",
                                                               "at most 4300 digits"],
         replace=[("terms = 12", "terms = " + "9" * 5000)]),
    # a size of 400 digits: before, the message spelled out all 400
    case("terms-400-digits-shortened", ["modes", "{study}"], ["discretisation.terms = 9999", "(400 characters)",
                                                              "[1, 400]"],
         replace=[("terms = 12", "terms = " + "9" * 400)]),
    case("modes-option-400-digits-shortened", ["modes", "{study}", "--modes", "9" * 400],
         ["--modes = 9999", "(400 characters)", "[1, 1000]"]),
    # -- keys that the table's model does not use: before, ignored (a typo of the model went unnoticed) ----------
    case("actuator-natural-frequency-on-a-force", ["modes", "{study}"],
         ["actuator[0].natural_frequency", "model = 'second_order'", "this one has model = 'force'"],
         replace=[(ACTUATOR, ACTUATOR + "\nnatural_frequency = 100.0")]),
    case("actuator-gap-on-a-second-order", ["modes", "{study}"],
         ["actuator[0].gap", "model = 'electromagnet'", "model = 'second_order'"],
         replace=[(ACTUATOR, ACTUATOR + "\nmodel = 'second_order'\ngap = 0.001")]),
    case("actuator-inductance-on-a-current-drive", ["modes", "{study}"],
         ["actuator[0].inductance", "drive = 'voltage'", "drive = 'current'"],
         replace=[(ACTUATOR, ACTUATOR + "\nmodel = 'electromagnet'\ninductance = 0.004")]),
    case("actuator-bandwidth-on-a-voltage-drive", ["modes", "{study}"],
         ["actuator[0].bandwidth", "drive = 'current'", "drive = 'voltage'"],
         replace=[(ACTUATOR, ACTUATOR + "\nmodel = 'electromagnet'\ndrive = 'voltage'\nbandwidth = 1e4")]),
    case("load-components-on-a-spring", ["modes", "{study}"],
         ["load[1].components = 'both'", "only follower loads have components"],
         extra="\n[[load]]\nkind = 'spring'\nvalue = 1.0\ncomponents = 'both'\n"),
    # -- empty lists and unclear messages -------------------------------------------------------------------------
    case("stress-profile-empty", ["modes", "{study}"], ["stress.profile = []", "at least two [y, N_x] pairs"],
         text=PLATE, extra="\n[stress]\nprofile = []\n"),
    case("damping-modal-empty", ["modes", "{study}"], ["damping.modal: 0 ratios", "allowed: 1 to 10000"],
         extra="\n[damping]\nmodal = []\n"),
    # before: 'no unit for a area load of kind 'feed'', naming no load
    case("plate-feed-over-an-area", ["modes", "{study}"],
         ["load[0].kind = 'feed'", "edge = 'cutting' only", "over an area"],
         text=PLATE, extra="\n[[load]]\nkind = 'feed'\nvalue = 1e3\n"),
    # before: accepted, every growth rate 1e292 1/s and listed as stable
    case("plate-guide-rotational-spring-beyond-range", ["modes", "{study}"], ["guide[0].k_R = 1e+300", "[0, 1e+12]"],
         text=PLATE, extra="\n[[guide]]\nat = 0.4\nrotation = 'elastic'\nk_R = 1e300\n"),
    # two guides 1e-5 of the span apart: before, accepted, the lowest frequency 0.5 % off and the critical speed
    # wrong, without a warning (their element is ~(span / h)^4 = 1e20 times stiffer than the blade)
    case("plate-guides-closer-than-the-shortest-element", ["modes", "{study}"],
         ["element ends at x = 0.4 and 0.400008 m", "allowed at least 0.0001 of the span", "rotation = 'clamped'"],
         text=PLATE, extra="\n[[guide]]\nat = 0.4\n\n[[guide]]\nat = 0.400008\n"),
    # a point load 1e-5 of the span from an end: the element at the end likewise
    case("beam-point-load-next-to-an-end", ["modes", "{study}"],
         ["element ends at x = 0 and 8e-06 m", "allowed at least 0.0001 of the span"],
         extra="\n[[load]]\nkind = 'spring'\nvalue = 100.0\nat = 8e-6\n"),
    # before: '--out '': already exists' (the empty name is the current folder), a folder or /dev/null likewise
    case("init-out-empty", ["init", "narrow", "--out", ""], ["--out ''", "expected a file name"]),
    case("init-out-a-folder", ["init", "narrow", "--out", "{out}"], ["--out", "is a folder"]),
    case("init-out-a-device", ["init", "narrow", "--out", "/dev/null"], ["--out '/dev/null'", "not a regular file"]),
    # -- keys the [ramp] force does not use: before, ignored -------------------------------------------------------
    case("ramp-amplitude-of-a-random-force", ["modes", "{study}"],
         ["ramp.amplitude", "only a sinusoid force has it", "ramp.disturbance = 'sinusoid'"],
         extra="\n[ramp]\nspeed = '0:10:1'\ndisturbance = 'random'\namplitude = 2.0\n"),
    case("ramp-intensity-of-the-impulse-disturbance", ["modes", "{study}"],
         ["ramp.intensity", "only a random force has it", "'impulse'"], extra="\n[ramp]\nspeed = '0:10:1'\nintensity = 2.0\n"),
    case("simulate-modes-beyond-the-model", ["simulate", "{study}", "--ramp", "speed=0:1:0.01", "--modes", "500"],
         ["modes = 500 (--modes N", "[1, 12]"]),
    # -- the same thing twice, signs: before, accepted ------------------------------------------------------------
    case("placement-candidate-twice", ["modes", "{study}"],
         ["placement.candidates[1] = 0.1", "placement.candidates[0] is already there"],
         replace=[('[controller]\nkind = "rate"\ngain = 1.0',
                   '[controller]\nname = "E"\nkind = "envelope"\norder = 2\nenvelope = { speed = "0:30" }')],
         extra="\n[placement]\ncontroller = 'E'\ncandidates = [0.1, 0.1]\n"),
    # -- physical values far beyond use: before, accepted and a crash deep inside or a silently cut curve --------
    # highest_hz = 1e300: the Bode plot ended near 1e154 Hz (s^2 overflowed), without a word
    case("frequency-response-highest-beyond-range", ["modes", "{study}"],
         ["analysis.frequency_response.highest_hz = 1e+300", "[1e-06, 1e+09]"],
         extra="\n[analysis.frequency_response]\nlowest_hz = 1\nhighest_hz = 1e300\n"),
    case("frequency-response-lowest-beyond-range", ["modes", "{study}"],
         ["analysis.frequency_response.lowest_hz = 1e-300", "[1e-06, 1e+09]"],
         extra="\n[analysis.frequency_response]\nlowest_hz = 1e-300\nhighest_hz = 10\n"),
    # gain = 1e300: design printed LAPACK's complaints on standard output, then 'Array must not contain infs'
    *[case(f"sensor-{key}-{value}", ["modes", "{study}"], [f"sensor[0].{key} = {shown}", allowed],
           replace=[(SENSOR, f"{SENSOR}\n{key} = {value}")])
      for key, value, shown, allowed in (("gain", "1e300", "1e+300", "[1e-100, 1e+100]"),
                                         ("gain", "-1e-300", "-1e-300", "[1e-100, 1e+100]"),
                                         ("noise", "1e300", "1e+300", "[0, 1e+100]"),
                                         ("bandwidth", "1e300", "1e+300", "[0.001, 1e+10]"))],
    # natural_frequency = 1e300: a traceback (infs in the plant); damping_ratio = 1e50: "uncontrollable mode"
    *[case(f"actuator-{key}-{value}", ["modes", "{study}"], [f"actuator[0].{key} = {shown}", allowed],
           replace=[(ACTUATOR, f"{ACTUATOR}\nmodel = '{model}'\n{key} = {value}")])
      for model, key, value, shown, allowed in (
          ("second_order", "natural_frequency", "1e300", "1e+300", "[0.001, 1e+10]"),
          ("second_order", "natural_frequency", "1e-300", "1e-300", "[0.001, 1e+10]"),
          ("second_order", "damping_ratio", "1e50", "1e+50", "[0, 1000]"),
          ("electromagnet", "bandwidth", "1e-300", "1e-300", "[0.001, 1e+10]"),
          ("electromagnet", "force_constant", "1e-300", "1e-300", "[1e-100, 1e+100]"),
          ("electromagnet'\ndrive = 'voltage", "resistance", "1e300", "1e+300", "[1e-100, 1e+100]"))],
    # -- an unknown parameter name: before, the message did not say which option it came from ------------------
    case("sweep-over-unknown-name-names-the-option", ["sweep", "{study}", "--over", "colour=0:1:3"],
         ["--over colour=0:1:3: unknown parameter 'colour'", "numeric parameters: tension, speed"]),
    case("analyse-over-unknown-name-names-the-option",
         ["analyse", "{study}", "--controller", "{K}", "--over", "colour=0:1:3"],
         ["--over colour=0:1:3: unknown parameter 'colour'", "numeric parameters: tension, speed"]),
    case("analyse-certify-unknown-name-names-the-option",
         ["analyse", "{study}", "--controller", "{K}", "--certify", "width=0.01:0.02"],
         ["--certify width=0.01:0.02: unknown parameter 'width'", "numeric parameters: tension, speed",
          "blade.width"]),
    # -- K.json: before, any kind and a prewarp above Nyquist were accepted; a 5000-digit integer quoted Python ---
    *[case(f"K-kind-{what}", ["analyse", "{study}", "--controller", "{K}"],
           ["K.json: kind = ", "a name of 1 to 64 letters, digits and underscores", "'hinf_loopshaping'"],
           K=dict(bad.GOOD_K, kind=kind))
      for what, kind in (("markup", "<b>lqg</b>"), ("two-lines", "lqg\nrate"), ("empty", ""), ("long", "k" * 65))],
    case("K-discrete-prewarp-above-nyquist", ["analyse", "{study}", "--controller", "{K}"],
         ["K.json: discrete.prewarp = 10000 rad/s", "below the Nyquist frequency", "3141.59 rad/s"],
         K=dict(bad.GOOD_K, discrete=dict(bad.GOOD_KD, prewarp=1e4))),
    case("K-discrete-prewarp-of-zoh", ["simulate", "{study}", "--ramp", "speed=0:1:0.01", "--controller", "{K}"],
         ["K.json: discrete.prewarp = 100 rad/s", "only for method 'tustin'", "'zoh'"],
         K=dict(bad.GOOD_K, discrete=dict(bad.GOOD_KD, method="zoh", prewarp=100.0))),
    case("K-integer-of-5000-digits", ["analyse", "{study}", "--controller", "{K}"],
         ["K.json: an integer of 5000 digits", "at most 4300 digits", "at most 1e+100"], absent=["set_int_max_str_digits"],
         K='{"A": [], "B": [], "C": [], "D": [[' + "9" * 5000 + ']]}'),
    *[case(f"measured-{what}", ["modes", "{study}"], ["analysis.frequency_response.measured", "m.csv", expect],
           extra="\n[analysis.frequency_response]\nlowest_hz = 1\nhighest_hz = 10\nmeasured = 'm.csv'\n",
           files={"m.csv": "frequency_hz,magnitude,phase_deg\n" + rows})
      for what, rows, expect in (("negative-magnitude", "1,-2,0\n2,3,4\n", "'magnitude' has a negative value"),
                                 ("frequency-twice", "2,2,0\n1,1,0\n2,3,4\n", "2 Hz is given twice"))],
]


@pytest.mark.parametrize("broken", CASES)
def test_more_bad_input_exit_2_one_line_nothing_written(capsys, tmp_path, broken):
    bad.test_bad_input_exit_2_one_line_nothing_written(capsys, tmp_path, broken)


@pytest.mark.parametrize("blocked", ["journal", "lock"])
def test_grid_journal_or_lock_that_is_a_folder(capsys, tmp_path, blocked):
    """A folder where a grid keeps its journal or lock: before, a traceback (IsADirectoryError)."""
    from sawblade.cli import main
    from sawblade.grid import journal_path, lock_path

    names = bad._write_inputs(tmp_path, {})
    out = tmp_path / "out" / "a.nc"
    (journal_path(out) if blocked == "journal" else lock_path(out)).mkdir()
    status = main(["analyse", names["{study}"], "--controller", names["{K}"], "--over", "speed=0:10:2", "--out",
                   str(out)])
    _, err = capsys.readouterr()
    assert status == 2 and len(err.strip().splitlines()) == 1, err
    assert ("a.nc.partial.jsonl: is not a file" if blocked == "journal" else "a.nc.lock: cannot be made") in err
    assert not out.exists()


def test_converge_modes_beyond_the_reference_are_the_reference_modes(capsys, tmp_path):
    """converge --modes 50 of 4 to 6 terms: before, a traceback (operands could not be broadcast); now the modes of
    the reference model, as ``modes --modes`` gives those of the model."""
    import json

    from sawblade.cli import main

    names = bad._write_inputs(tmp_path, {})
    assert main(["converge", names["{study}"], "--terms", "4:6", "--modes", "50", "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert data["reference_terms"] == 14 and len(data["reference_frequencies_rad_s"]) == 14
    assert all(len(row) == 14 for rows in data["relative_error"].values() for row in rows)


def test_scheduler_address_of_a_server_that_is_not_dask(capsys, tmp_path):
    """--scheduler at a port where a server answers with bytes that are not dask's protocol: before, a traceback
    (numpy's MemoryError: dask read a message length of 3 EiB from the reply); now one line, exit 2."""
    import socket
    import threading

    from sawblade.cli import main

    pytest.importorskip("distributed")
    server = socket.socket()
    server.bind(("127.0.0.1", 0))
    server.listen(4)

    def answer():
        while True:
            try:
                connection, _ = server.accept()
            except OSError:
                return
            with connection:
                connection.sendall(b"HTTP/1.1 400 Bad Request\r\n" * 8)

    threading.Thread(target=answer, daemon=True).start()
    names = bad._write_inputs(tmp_path, {})
    address = "tcp://127.0.0.1:%d" % server.getsockname()[1]
    try:
        status = main(["analyse", names["{study}"], "--controller", names["{K}"], "--over", "speed=0:10:2",
                        "--scheduler", address, "--json"])
    finally:
        server.close()
    out, err = capsys.readouterr()
    lines = err.strip().splitlines()
    assert status == 2 and out == "", err
    assert f"--scheduler '{address}': the server there did not answer as a dask scheduler" in lines[-1], err
    assert not any(line.startswith("Traceback") for line in lines), err
