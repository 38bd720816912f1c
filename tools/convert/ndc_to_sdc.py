#!/usr/bin/env python3
"""Convert a PyTorch state_dict of NDC's CNN_3d_rec7 (czq142857/NDC, model.py) to an sdc
model file.

NDC's parameter names: conv_0 (1->64, 3^3), conv_1, conv_2 (64->64, 3^3), conv_3, conv_4
(64->64, 1^3) and the head conv_out_float (64->3, 1^3; the vertex offsets) or conv_out_bool
(the sign classifier, not converted). A "module." prefix (DataParallel) is stripped.

    /usr/bin/python3 tools/convert/ndc_to_sdc.py network_float.pth out.sdcnn [--head linear]

NDC's own network has a linear head (its offsets are clipped at test time); --head sigmoid
--head-scale 10 gives SDC's scaled sigmoid on top of the same weights.
"""
import argparse
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import sdc_model  # noqa: E402

NAMES = ["conv_0", "conv_1", "conv_2", "conv_3", "conv_4", "conv_out_float"]


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("state_dict")
    ap.add_argument("output")
    ap.add_argument("--head", choices=["linear", "sigmoid"], default="linear")
    ap.add_argument("--head-scale", type=float, default=10.0)
    args = ap.parse_args()
    import torch
    sd = torch.load(args.state_dict, map_location="cpu")
    if isinstance(sd, dict) and "state_dict" in sd:
        sd = sd["state_dict"]
    sd = {k[7:] if k.startswith("module.") else k: v for k, v in sd.items()}
    layers = []
    for name in NAMES:
        w, b = sd.get(name + ".weight"), sd.get(name + ".bias")
        if w is None or b is None:
            sys.exit("missing %s.weight / %s.bias in %s (keys: %s)" %
                     (name, name, args.state_dict, ", ".join(sorted(sd))))
        w = w.detach().float().numpy()
        if w.ndim != 5 or w.shape[2] != w.shape[3] or w.shape[3] != w.shape[4]:
            sys.exit("%s.weight has shape %s, expected [OC, C, k, k, k]" % (name, w.shape))
        layers.append({"kernel": w.shape[2], "in_ch": w.shape[1], "out_ch": w.shape[0],
                       "weight": w, "bias": b.detach().float().numpy()})
    for a, b in zip(layers, layers[1:]):
        if a["out_ch"] != b["in_ch"]:
            sys.exit("channel mismatch between layers")
    sdc_model.write(args.output, layers, head=args.head, head_scale=args.head_scale)
    n = sum(L["weight"].size + L["bias"].size for L in layers)
    print("wrote %s: %d layers, %d parameters" % (args.output, len(layers), n))


if __name__ == "__main__":
    main()
