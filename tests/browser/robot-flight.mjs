// Writes a made-up flight of the test robot tests/robots/hexarm (a view test, not physics):
// its states (the header of an open-loop replay of the robot) and inputs, 4 s at 10 ms,
// into the folder given as the first argument.
import fs from 'node:fs';
import path from 'node:path';

const dir = process.argv[2];
const joints = ['shoulder_yaw', 'shoulder_pitch', 'slide'];
const cols = ['t', 'x', 'y', 'z', 'phi', 'theta', 'psi', ...joints,
  'vx', 'vy', 'vz', 'dphi', 'dtheta', 'dpsi', ...joints.map((j) => 'd' + j)];
const rows = [cols.join(',')];
for (let k = 0; k <= 400; k++) {
  const t = k * 0.01;
  const q = [0.8 * Math.sin(t), 0.6 + 0.5 * Math.sin(1.5 * t), 0.05 * (1 + Math.sin(2 * t))];
  rows.push([t, 0.3 * Math.sin(t), 0.1 * t, 1 + 0.05 * t, 0.05, -0.04, 0.4 * t, ...q,
    ...new Array(9).fill(0)].join(','));
}
fs.writeFileSync(path.join(dir, 'hexarm-states.csv'), rows.join('\n') + '\n');
const inputs = ['t,u1,u2,u3,u4,u5,u6,tau1,tau2,tau3'];
for (let k = 0; k <= 8; k++) {
  const t = 0.5 * k;
  const u = [1, 2, 3, 4, 5, 6].map((i) => (6.25 + 5.5 * Math.sin(t + i)).toFixed(3));
  inputs.push([t, ...u, 0, 0, 0].join(','));
}
fs.writeFileSync(path.join(dir, 'hexarm-inputs.csv'), inputs.join('\n') + '\n');
