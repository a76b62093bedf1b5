% mechanical_domain_init.m: parameters of the electric drive of the
% tutorial's section 4 (shared/reference/electric-drive.md, section 3):
% the Modelica Standard Library's default permanent magnet machine
% (SM_PermanentMagnetData, damper cage off) with the tutorial's motor
% inertia, on a 400 V DC link with a 10 kHz two-level inverter, and a
% discrete field-oriented current control tuned by pole-zero cancellation.
Vdc = 400;                        % DC link voltage [V]
fsw = 10e3;                       % switching frequency [Hz]
Ts = 1/fsw;                       % control period: one carrier period [s]
p = 2;                            % pole pairs
Rs = 0.03;                        % stator resistance [Ohm]
Ld = 0.4/(2*pi*50);               % d-axis inductance, leakage + magnetizing [H]
Lq = Ld;                          % q-axis inductance (non-salient) [H]
psi_m = sqrt(2)*112.3/(2*pi*50);  % magnet flux linkage, peak [V*s]
J_m = 0.014;                      % rotor inertia: the tutorial's motor [kg*m^2]
wc = 2*pi*200;                    % current-loop bandwidth [rad/s]
Kp = wc*Ld;                       % PI proportional gain [V/A]
Ki = wc*Rs;                       % PI integral gain [V/(A*s)]
I_max = 200;                      % current reference limit, peak [A]
