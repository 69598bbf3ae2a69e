# Colour classes for magpie::perception (object_detection). CIE L*a*b* boxes in CIE units:
# L* in [0, 100], a* and b* in [-128, 127]; first matching class wins. diameter_m is the known
# metric size l used by the inverse projection; shape: disc | square | any.
colors:
  - {name: red, L: [20, 80], a: [35, 127], b: [15, 127], diameter_m: 0.2, shape: disc}
  - {name: green, L: [20, 90], a: [-128, -30], b: [10, 127], diameter_m: 0.2, shape: disc}
  - {name: blue, L: [10, 70], a: [-20, 80], b: [-128, -35], diameter_m: 0.2, shape: disc}
