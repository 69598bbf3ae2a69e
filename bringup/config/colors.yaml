# Colour classes for magpie::perception (object_detection): CIE L*a*b* boxes in CIE units
# (L* 0..100, a*/b* -128..127; a colour may be a stack of boxes sliced along L*), the known
# diameter l used by the inverse projection [m] and the expected shape (disc | square | any).
#
# Fitted to the simulator renderer's colour table (sim/render ColorTable(): red, green, blue,
# yellow discs under its vignetting and noise) with:
#   magpie_eval_detection --seed 1 --samples /tmp/samples --resolution 1024x768
#   # prints the magpie_tune_colors command with one sample rectangle per disc, then:
#   magpie_tune_colors --input /tmp/samples/color_samples.png --fit blue:... --fit green:... \
#       --fit red:... --fit yellow:... --fit-margin 4 --fit-slices 4 --write-colors colors.yaml
# On a real camera, refit on site from images of the real objects (see docs/perception.md).
colors:
  - name: blue
    diameter_m: 0.2
    shape: disc
    boxes:
      - {L: [13.2549, 22.4608], a: [20, 40], b: [-64, -44]}
      - {L: [21.4608, 25.598], a: [24, 43], b: [-69, -51]}
      - {L: [24.598, 27.5588], a: [27, 45], b: [-73, -55]}
      - {L: [26.5588, 33.4118], a: [29, 46], b: [-75, -58]}
  - name: green
    diameter_m: 0.2
    shape: disc
    boxes:
      - {L: [29.3333, 40.1078], a: [-46, -32], b: [26, 41]}
      - {L: [39.1078, 45.2059], a: [-51, -37], b: [30, 45]}
      - {L: [44.2059, 48.3431], a: [-53, -41], b: [33, 47]}
      - {L: [47.3431, 55.7647], a: [-56, -44], b: [36, 50]}
  - name: red
    diameter_m: 0.2
    shape: disc
    boxes:
      - {L: [23.8431, 34.6176], a: [43, 60], b: [30, 46]}
      - {L: [33.6176, 38.1471], a: [51, 64], b: [36, 51]}
      - {L: [37.1471, 40.5], a: [54, 66], b: [39, 52]}
      - {L: [39.5, 47.9216], a: [57, 70], b: [41, 56]}
  - name: yellow
    diameter_m: 0.2
    shape: disc
    boxes:
      - {L: [57.1765, 68.7353], a: [-13, 2], b: [58, 73]}
      - {L: [67.7353, 72.2647], a: [-13, 1], b: [64, 76]}
      - {L: [71.2647, 77.3627], a: [-14, 0], b: [67, 80]}
      - {L: [76.3627, 86.7451], a: [-14, 0], b: [72, 85]}
