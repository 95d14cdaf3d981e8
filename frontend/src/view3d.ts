// What the 3D view draws, in words, per controller (the legend under the view). The scenes themselves are
// drawn by the backend's viewer (backend/viewer/scene.py); keep the two in step.

const ELBOW = [
  "Pale blue: the healthy arm (the reference).",
  "Skin colour: the affected forearm; the bar beside it is the exoskeleton link, in the colour of the mode.",
  "The elbow joint grows and reddens as the applied stiffness rises.",
];

const PLANAR = [
  "The robot's two links (shoulder, elbow, handle) in the colour of the mode; pale blue: the reference posture.",
  "Blue line: the desired hand path (blue dot: where the hand should be now); dark line: the hand's last 3 s.",
  "The handle grows and reddens as the applied stiffness rises within the controller's range.",
];

/** The legend of the 3D view of a session run by `controller`. */
export function viewLegend(controller: string): string[] {
  if (controller === "stiffness_mapping") return ["Seen from behind and above the patient: the table top, 10 cm squares.", ...PLANAR];
  if (controller === "prescribed_performance")
    return [
      "Seen from the patient's right side (forward is to the right), 10 cm squares.",
      ...PLANAR,
      "Purple box: the prescribed-performance bound around the desired position; the hand's error stays inside it.",
    ];
  return ["Seen from the side: flexion raises the forearm to the right.", ...ELBOW];
}
