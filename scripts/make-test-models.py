#!/usr/bin/env python3
"""Writes the tiny ONNX models of girth's model tests into tests/models/ (no torch, no weights).

Each model has exactly the input and output names, shapes and element types of a real export,
and a small graph of standard operators whose output depends on its inputs in a way a test can
predict, so a test proves that the image, the prompts and the embeddings reach the model through
the right transforms and that the result comes back in image coordinates.

    python3 -m venv .venv && .venv/bin/pip install onnx==1.23.2 numpy
    .venv/bin/python scripts/make-test-models.py

SAM 1 (the official `scripts/export_onnx_model.py` of segment-anything; samexporter's encoder)
  sam1_encoder.onnx            x [1,3,1024,1024] -> image_embeddings [1,256,64,64]
  sam1_encoder_input_image.onnx  the same with samexporter's input name `input_image`
  sam1_decoder.onnx            image_embeddings, point_coords [1,N,2], point_labels [1,N],
                               mask_input [1,1,256,256], has_mask_input [1], orig_im_size [2]
                               -> masks [1,1,H,W], iou_predictions [1,1], low_res_masks [1,1,256,256]
                               (--return-single-mask)
  sam1_decoder_multi.onnx      the same with 4 masks (mask 0 = the single-mask token)
  sam1_decoder_masks_only.onnx the single-mask decoder without the low_res_masks output
SAM 2 (samexporter's export_sam2.py)
  sam2_encoder.onnx            image [1,3,1024,1024] -> high_res_feats_0 [1,32,256,256],
                               high_res_feats_1 [1,64,128,128], image_embed [1,256,64,64]
  sam2_decoder.onnx            image_embed, high_res_feats_0, high_res_feats_1,
                               point_coords [L,N,2], point_labels [L,N], mask_input [L,1,256,256],
                               has_mask_input [L] -> masks [L,3,256,256], iou_predictions [L,3]
  sam2_decoder_single.onnx     the same with 1 mask
  sam2_decoder_orig_size.onnx  the layout of other SAM 2 exporters: also orig_im_size [2], masks
                               [1,3,H,W] at the image's size (bilinear from the 256x256 logits)
YOLOv8 (ultralytics' ONNX export, with its metadata: task, kpt_shape, imgsz, names, stride)
  yolov8_pose.onnx             images [1,3,640,640] -> output0 [1, 5 + 3K, 4], K = 4
  yolov8_det.onnx              images [1,3,640,640] -> output0 [1, 4 + C, 4], C = 2
Bad models, for the error messages
  bad_decoder_names.onnx       a SAM 1 decoder whose `point_coords` is called `coords`
  bad_encoder_shape.onnx       a SAM 1 encoder taking [1,3,512,512]
  bad_decoder_outputs.onnx     a SAM 1 decoder without `iou_predictions`
  bad_yolo_nms.onnx            a YOLOv8-pose export with its own NMS (output0 [1,300,57])

Toy encoders: AveragePool 16x16 (4x4, 8x8 for SAM 2's high-resolution features), then a 1x1
convolution whose weights are all 1/3 and whose bias is 0: every channel of the embedding is the
channel mean of the pooled, normalised image.

Toy decoders, in the model's 1024x1024 frame, on the 256x256 low-resolution grid whose cell
(i, j) has its centre at (4j + 2, 4i + 2) (half-pixel convention, as SAM's bilinear upsampling);
like SAM's prompt encoder they first add 0.5 to every point (a point is a pixel index, its
centre half a pixel further):
  centre c = mean of the points labelled 1; when there are none, mean of the box corners
             (labels 2 and 3); points labelled 0 (negative) and -1 (padding) do not move it
  low_k    = clip(10 (R_k^2 - |p - c|^2) / R_k^2 + has_mask_input * mask_input, -32, 32), then
             -10 within 40 model pixels of any negative point
  iou_k    = mean(image embedding) + OFFSET_k + 0.01 * (number of points labelled -1)
SAM 1's `masks` output is SAM's own mask_postprocessing of low_res_masks: bilinear (half_pixel)
resize to 1024x1024, crop to the resized-longest-side size floor(orig * 1024 / max(orig) + 0.5),
bilinear resize to orig_im_size (H, W).

Toy YOLOv8 (input: RGB / 255, letterboxed): object A is the pixels with red > 0.9, object B those
with green > 0.9. For each: centre = centroid of its pixels, w = the widest row's count, h = the
tallest column's count (pixels of the 640 frame). Anchors (columns of output0):
  0: A, confidence 0.9    1: A shifted 2 px right, confidence 0.8 (NMS must drop it)
  2: B, confidence 0.7 (0 when B is absent)    3: A's box, confidence 0.05 (below the threshold)
Pose keypoints of a detection: (cx - w/4, cy), (cx + w/4, cy), (cx, cy - h/4), (cx, cy + h/4) with
visibilities 0.9, 0.9, 0.9, 0.2. Detection class scores: A -> class 0, B -> class 1 (the other
class 0.01).
"""
import os

import numpy as np
import onnx
from onnx import TensorProto as TP
from onnx import helper as h
from onnx import numpy_helper as nh

OPSET = 17
IR = 8
OUT = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "tests", "models")
os.makedirs(OUT, exist_ok=True)


def const(name, arr, dtype=np.float32):
    return nh.from_array(np.asarray(arr, dtype=dtype), name)


def save(graph, name, metadata=None):
    m = h.make_model(graph, opset_imports=[h.make_opsetid("", OPSET)], producer_name="girth-test")
    m.ir_version = IR
    for k, v in (metadata or {}).items():
        p = m.metadata_props.add()
        p.key, p.value = k, v
    onnx.checker.check_model(m, full_check=True)
    path = os.path.join(OUT, name)
    onnx.save(m, path)
    print(f"{os.path.relpath(path)}: {os.path.getsize(path)} bytes")


def vi(name, shape):
    return h.make_tensor_value_info(name, TP.FLOAT, shape)


# ------------------------------------------------------------------------------------ encoders
def pooled_conv(inp, out, pool, cout, nodes, inits):
    p = f"{out}_pool"
    nodes.append(h.make_node("AveragePool", [inp], [p], kernel_shape=[pool, pool], strides=[pool, pool]))
    inits.append(const(f"{out}_W", np.full((cout, 3, 1, 1), 1.0 / 3.0)))
    inits.append(const(f"{out}_B", np.zeros(cout)))
    nodes.append(h.make_node("Conv", [p, f"{out}_W", f"{out}_B"], [out], kernel_shape=[1, 1]))


def sam1_encoder(name, input_name, side=1024):
    nodes, inits = [], []
    pooled_conv(input_name, "image_embeddings", 16 * side // 1024, 256, nodes, inits)
    g = h.make_graph(nodes, "sam1_encoder", [vi(input_name, [1, 3, side, side])],
                     [vi("image_embeddings", [1, 256, 64, 64])], inits)
    save(g, name)


sam1_encoder("sam1_encoder.onnx", "x")
sam1_encoder("sam1_encoder_input_image.onnx", "input_image")
sam1_encoder("bad_encoder_shape.onnx", "x", side=512)

nodes, inits = [], []
pooled_conv("image", "high_res_feats_0", 4, 32, nodes, inits)
pooled_conv("image", "high_res_feats_1", 8, 64, nodes, inits)
pooled_conv("image", "image_embed", 16, 256, nodes, inits)
g = h.make_graph(nodes, "sam2_encoder", [vi("image", [1, 3, 1024, 1024])],
                 [vi("high_res_feats_0", [1, 32, 256, 256]), vi("high_res_feats_1", [1, 64, 128, 128]),
                  vi("image_embed", [1, 256, 64, 64])], inits)
save(g, "sam2_encoder.onnx")


# ------------------------------------------------------------------------------------ decoders
def lowres_nodes(emb, coords, radii, iou_offset, nodes, inits, low_out, iou_out):
    """The toy decoder core for the first label batch (see the module doc)."""
    k = len(radii)
    cells = np.arange(256, dtype=np.float32) * 4 + 2
    inits += [
        const("gx", cells.reshape(1, 1, 256)),
        const("gy", cells.reshape(1, 256, 1)),
        const("r2", (np.asarray(radii) ** 2).reshape(1, k, 1, 1)),
        const("neg_r2", 40.0 ** 2),
        const("ten", 10.0),
        const("minus_ten", -10.0),
        const("zero_f", 0.0),
        const("one_f", 1.0),
        const("two_f", 2.0),
        const("three_f", 3.0),
        const("minus_one_f", -1.0),
        const("hundredth", 0.01),
        const("half_px", 0.5),
        const("lo", -32.0),
        const("hi", 32.0),
        const("idx0", 0, np.int64),
        const("idx1", 1, np.int64),
        const("axis0", [0], np.int64),
        const("shape_n11", [-1, 1, 1], np.int64),
        const("shape_1111", [1, 1, 1, 1], np.int64),
        const("shape_11hw", [1, 1, 256, 256], np.int64),
        const("shape_m1111", [-1, 1, 1, 1], np.int64),
        const("iou_off", np.asarray(iou_offset).reshape(1, k)),
    ]
    f = lambda *a, **kw: nodes.append(h.make_node(*a, **kw))  # noqa: E731
    f("Reshape", ["has_mask_input", "shape_m1111"], ["has_mask_input_4d"])
    f("Gather", [coords, "idx0"], ["pc_in"], axis=0)                   # [N,2]
    f("Add", ["pc_in", "half_px"], ["pc"])                             # SAM: + 0.5, pixel centre
    f("Gather", ["pc", "idx0"], ["px"], axis=1)                        # [N]
    f("Gather", ["pc", "idx1"], ["py"], axis=1)
    f("Gather", ["point_labels", "idx0"], ["pl"], axis=0)              # [N]
    # weights: positives, else box corners
    f("Equal", ["pl", "one_f"], ["is_pos_b"])
    f("Cast", ["is_pos_b"], ["is_pos"], to=TP.FLOAT)
    f("Equal", ["pl", "two_f"], ["is_c0_b"])
    f("Equal", ["pl", "three_f"], ["is_c1_b"])
    f("Or", ["is_c0_b", "is_c1_b"], ["is_box_b"])
    f("Cast", ["is_box_b"], ["is_box"], to=TP.FLOAT)
    f("ReduceSum", ["is_pos", "axis0"], ["n_pos"], keepdims=0)
    f("Equal", ["n_pos", "zero_f"], ["no_pos"])
    f("Where", ["no_pos", "is_box", "is_pos"], ["w"])
    f("ReduceSum", ["w", "axis0"], ["w_sum"], keepdims=0)
    f("Max", ["w_sum", "one_f"], ["w_den"])
    f("Mul", ["w", "px"], ["wx"])
    f("Mul", ["w", "py"], ["wy"])
    f("ReduceSum", ["wx", "axis0"], ["sx"], keepdims=0)
    f("ReduceSum", ["wy", "axis0"], ["sy"], keepdims=0)
    f("Div", ["sx", "w_den"], ["cx_s"])
    f("Div", ["sy", "w_den"], ["cy_s"])
    f("Reshape", ["cx_s", "shape_1111"], ["cx"])
    f("Reshape", ["cy_s", "shape_1111"], ["cy"])
    f("Sub", ["gx", "cx"], ["dx"])                                     # [1,1,1,256]
    f("Sub", ["gy", "cy"], ["dy"])                                     # [1,1,256,1]
    f("Mul", ["dx", "dx"], ["dx2"])
    f("Mul", ["dy", "dy"], ["dy2"])
    f("Add", ["dx2", "dy2"], ["d2"])                                   # [1,1,256,256]
    f("Sub", ["r2", "d2"], ["r2_minus_d2"])                            # [1,k,256,256]
    f("Div", ["r2_minus_d2", "r2"], ["frac"])
    f("Mul", ["frac", "ten"], ["disk"])
    f("Mul", ["mask_input", "has_mask_input_4d"], ["mask_term"])
    f("Add", ["disk", "mask_term"], ["logit"])
    f("Clip", ["logit", "lo", "hi"], ["clipped"])
    # negative points carve disks of radius 40
    f("Reshape", ["px", "shape_n11"], ["pxn"])                         # [N,1,1]
    f("Reshape", ["py", "shape_n11"], ["pyn"])
    f("Sub", ["gx", "pxn"], ["ndx"])                                   # [N,1,256]
    f("Sub", ["gy", "pyn"], ["ndy"])                                   # [N,256,1]
    f("Mul", ["ndx", "ndx"], ["ndx2"])
    f("Mul", ["ndy", "ndy"], ["ndy2"])
    f("Add", ["ndx2", "ndy2"], ["nd2"])                                # [N,256,256]
    f("Less", ["nd2", "neg_r2"], ["near_b"])
    f("Cast", ["near_b"], ["near"], to=TP.FLOAT)
    f("Equal", ["pl", "zero_f"], ["is_neg_b"])
    f("Cast", ["is_neg_b"], ["is_neg"], to=TP.FLOAT)
    f("Reshape", ["is_neg", "shape_n11"], ["is_neg_n"])
    f("Mul", ["near", "is_neg_n"], ["near_neg"])
    f("ReduceMax", ["near_neg"], ["carve_any"], axes=[0], keepdims=0)  # [256,256]
    f("Reshape", ["carve_any", "shape_11hw"], ["carve"])
    f("Greater", ["carve", "zero_f"], ["carve_b"])
    f("Where", ["carve_b", "minus_ten", "clipped"], [low_out])
    # iou = mean(embedding) + offsets + 0.01 * (padding points)
    f("Equal", ["pl", "minus_one_f"], ["is_pad_b"])
    f("Cast", ["is_pad_b"], ["is_pad"], to=TP.FLOAT)
    f("ReduceSum", ["is_pad", "axis0"], ["n_pad"], keepdims=0)
    f("Mul", ["n_pad", "hundredth"], ["pad_term"])
    f("ReduceMean", [emb], ["emb_mean"], keepdims=0)
    f("Add", ["emb_mean", "iou_off"], ["iou_base"])
    f("Add", ["iou_base", "pad_term"], [iou_out])


def sam1_decoder(name, radii, iou_offset, low_res=True, coords="point_coords", iou_name="iou_predictions"):
    k = len(radii)
    nodes, inits = [], []
    lowres_nodes("image_embeddings", coords, radii, iou_offset, nodes, inits, "low_res_masks", iou_name)
    inits += [
        const("sizes_1024", [1, k, 1024, 1024], np.int64),
        const("k_prefix", [1, k], np.int64),
        const("f1024", 1024.0),
        const("half", 0.5),
        const("starts00", [0, 0], np.int64),
        const("axes23", [2, 3], np.int64),
    ]
    lin = dict(mode="linear", coordinate_transformation_mode="half_pixel")
    nodes += [
        h.make_node("Resize", ["low_res_masks", "", "", "sizes_1024"], ["up1024"], **lin),
        h.make_node("ReduceMax", ["orig_im_size"], ["max_side"], keepdims=1),
        h.make_node("Div", ["f1024", "max_side"], ["scale"]),
        h.make_node("Mul", ["orig_im_size", "scale"], ["scaled"]),
        h.make_node("Add", ["scaled", "half"], ["scaled_h"]),
        h.make_node("Floor", ["scaled_h"], ["prepad_f"]),
        h.make_node("Cast", ["prepad_f"], ["prepad"], to=TP.INT64),
        h.make_node("Slice", ["up1024", "starts00", "prepad", "axes23"], ["cropped"]),
        h.make_node("Cast", ["orig_im_size"], ["orig_i64"], to=TP.INT64),
        h.make_node("Concat", ["k_prefix", "orig_i64"], ["final_sizes"], axis=0),
        h.make_node("Resize", ["cropped", "", "", "final_sizes"], ["masks"], **lin),
    ]
    outputs = [vi("masks", [1, k, "H", "W"]), vi(iou_name, [1, k])]
    if low_res:
        outputs.append(vi("low_res_masks", [1, k, 256, 256]))
    g = h.make_graph(
        nodes, "sam1_decoder_toy",
        [vi("image_embeddings", [1, 256, 64, 64]), vi(coords, [1, "num_points", 2]),
         vi("point_labels", [1, "num_points"]), vi("mask_input", [1, 1, 256, 256]),
         vi("has_mask_input", [1]), vi("orig_im_size", [2])],
        outputs, inits)
    save(g, name)


sam1_decoder("sam1_decoder.onnx", [100.0], [0.5])
sam1_decoder("sam1_decoder_multi.onnx", [50.0, 100.0, 150.0, 200.0], [0.3, 0.6, 0.5, 0.4])
sam1_decoder("sam1_decoder_masks_only.onnx", [100.0], [0.5], low_res=False)
sam1_decoder("bad_decoder_names.onnx", [100.0], [0.5], coords="coords")
sam1_decoder("bad_decoder_outputs.onnx", [100.0], [0.5], iou_name="scores")


def sam2_decoder(name, radii, iou_offset):
    k = len(radii)
    nodes, inits = [], []
    # high_res_feats_0/1 are inputs the toy does not use (ONNX Runtime still checks their shapes).
    lowres_nodes("image_embed", "point_coords", radii, iou_offset, nodes, inits, "masks", "iou_predictions")
    g = h.make_graph(
        nodes, "sam2_decoder_toy",
        [vi("image_embed", [1, 256, 64, 64]), vi("high_res_feats_0", [1, 32, 256, 256]),
         vi("high_res_feats_1", [1, 64, 128, 128]), vi("point_coords", ["num_labels", "num_points", 2]),
         vi("point_labels", ["num_labels", "num_points"]), vi("mask_input", ["num_labels", 1, 256, 256]),
         vi("has_mask_input", ["num_labels"])],
        [vi("masks", ["num_labels", k, 256, 256]), vi("iou_predictions", ["num_labels", k])],
        inits)
    save(g, name)


def sam2_decoder_orig_size(name, radii, iou_offset):
    """A SAM 2 decoder of the other common layout: also `orig_im_size`, masks at (H, W)."""
    k = len(radii)
    nodes, inits = [], []
    lowres_nodes("image_embed", "point_coords", radii, iou_offset, nodes, inits, "low", "iou_predictions")
    inits.append(const("k_prefix", [1, k], np.int64))
    nodes += [
        h.make_node("Cast", ["orig_im_size"], ["orig_i64"], to=TP.INT64),
        h.make_node("Concat", ["k_prefix", "orig_i64"], ["final_sizes"], axis=0),
        h.make_node("Resize", ["low", "", "", "final_sizes"], ["masks"], mode="linear",
                    coordinate_transformation_mode="half_pixel"),
    ]
    g = h.make_graph(
        nodes, "sam2_decoder_orig_size_toy",
        [vi("image_embed", [1, 256, 64, 64]), vi("high_res_feats_0", [1, 32, 256, 256]),
         vi("high_res_feats_1", [1, 64, 128, 128]), vi("point_coords", ["num_labels", "num_points", 2]),
         vi("point_labels", ["num_labels", "num_points"]), vi("mask_input", ["num_labels", 1, 256, 256]),
         vi("has_mask_input", ["num_labels"]), vi("orig_im_size", [2])],
        [vi("masks", [1, k, "H", "W"]), vi("iou_predictions", ["num_labels", k])],
        inits)
    save(g, name)


sam2_decoder("sam2_decoder.onnx", [50.0, 100.0, 150.0], [0.4, 0.6, 0.5])
sam2_decoder_orig_size("sam2_decoder_orig_size.onnx", [50.0, 100.0, 150.0], [0.4, 0.6, 0.5])
sam2_decoder("sam2_decoder_single.onnx", [100.0], [0.5])


# ------------------------------------------------------------------------------------ YOLOv8
def yolo(name, pose):
    nodes, inits = [], []
    f = lambda *a, **kw: nodes.append(h.make_node(*a, **kw))  # noqa: E731
    cells = np.arange(640, dtype=np.float32) + 0.5
    inits += [
        const("gx", cells.reshape(1, 640)),
        const("gy", cells.reshape(640, 1)),
        const("thr", 0.9),
        const("one_f", 1.0),
        const("quarter", 0.25),
        const("shift", 2.0),
        const("c0", 0, np.int64),
        const("c1", 1, np.int64),
        const("b0", 0, np.int64),
        const("axes01", [0, 1], np.int64),
        const("axis0", [0], np.int64),
        const("axis1", [1], np.int64),
        const("shape1", [1], np.int64),
        const("shape_col", [1, -1, 1], np.int64),
    ]
    f("Gather", ["images", "b0"], ["img"], axis=0)                     # [3,640,640]
    rows = {}
    for obj, ch in (("a", "c0"), ("b", "c1")):
        f("Gather", ["img", ch], [f"{obj}_ch"], axis=0)                # [640,640]
        f("Greater", [f"{obj}_ch", "thr"], [f"{obj}_mb"])
        f("Cast", [f"{obj}_mb"], [f"{obj}_m"], to=TP.FLOAT)
        f("ReduceSum", [f"{obj}_m", "axes01"], [f"{obj}_area"], keepdims=0)
        f("Max", [f"{obj}_area", "one_f"], [f"{obj}_den"])
        f("Min", [f"{obj}_area", "one_f"], [f"{obj}_present"])
        f("Mul", [f"{obj}_m", "gx"], [f"{obj}_mx"])
        f("Mul", [f"{obj}_m", "gy"], [f"{obj}_my"])
        f("ReduceSum", [f"{obj}_mx", "axes01"], [f"{obj}_sx"], keepdims=0)
        f("ReduceSum", [f"{obj}_my", "axes01"], [f"{obj}_sy"], keepdims=0)
        f("Div", [f"{obj}_sx", f"{obj}_den"], [f"{obj}_cx"])
        f("Div", [f"{obj}_sy", f"{obj}_den"], [f"{obj}_cy"])
        f("ReduceSum", [f"{obj}_m", "axis1"], [f"{obj}_rowc"], keepdims=0)   # per row
        f("ReduceMax", [f"{obj}_rowc"], [f"{obj}_w"], keepdims=0)
        f("ReduceSum", [f"{obj}_m", "axis0"], [f"{obj}_colc"], keepdims=0)   # per column
        f("ReduceMax", [f"{obj}_colc"], [f"{obj}_h"], keepdims=0)
        f("Mul", [f"{obj}_w", "quarter"], [f"{obj}_qw"])
        f("Mul", [f"{obj}_h", "quarter"], [f"{obj}_qh"])
        f("Sub", [f"{obj}_cx", f"{obj}_qw"], [f"{obj}_k0x"])
        f("Add", [f"{obj}_cx", f"{obj}_qw"], [f"{obj}_k1x"])
        f("Sub", [f"{obj}_cy", f"{obj}_qh"], [f"{obj}_k2y"])
        f("Add", [f"{obj}_cy", f"{obj}_qh"], [f"{obj}_k3y"])
        f("Add", [f"{obj}_cx", "shift"], [f"{obj}_cx_shift"])
        rows[obj] = obj

    def scalar(name, value):
        inits.append(const(name, value))
        return name

    scalar("conf_a", 0.9)
    scalar("conf_dup", 0.8)
    scalar("conf_b_full", 0.7)
    scalar("conf_low", 0.05)
    if not pose:
        scalar("other", 0.01)
    scalar("vis_hi", 0.9)
    scalar("vis_lo", 0.2)
    f("Mul", ["b_present", "conf_b_full"], ["conf_b"])

    def kps(obj, cx):
        return [f"{obj}_k0x", f"{obj}_cy", "vis_hi", f"{obj}_k1x", f"{obj}_cy", "vis_hi",
                cx, f"{obj}_k2y", "vis_hi", cx, f"{obj}_k3y", "vis_lo"]

    def anchor(i, obj, cx, conf, cls):
        box = [cx, f"{obj}_cy", f"{obj}_w", f"{obj}_h"]
        if pose:
            vals = box + [conf] + kps(obj, cx)
        else:
            vals = box + ([conf, "other"] if cls == 0 else ["other", conf])
        parts = []
        for j, v in enumerate(vals):
            f("Reshape", [v, "shape1"], [f"an{i}_{j}"])
            parts.append(f"an{i}_{j}")
        f("Concat", parts, [f"an{i}_flat"], axis=0)
        f("Reshape", [f"an{i}_flat", "shape_col"], [f"an{i}"])
        return f"an{i}"

    cols = [
        anchor(0, "a", "a_cx", "conf_a", 0),
        anchor(1, "a", "a_cx_shift", "conf_dup", 0),
        anchor(2, "b", "b_cx", "conf_b", 1),
        anchor(3, "a", "a_cx", "conf_low", 0),
    ]
    f("Concat", cols, ["output0"], axis=2)
    n_rows = 5 + 3 * 4 if pose else 4 + 2
    g = h.make_graph(nodes, name, [vi("images", [1, 3, 640, 640])], [vi("output0", [1, n_rows, 4])], inits)
    meta = {
        "description": "girth test model with the signature of an Ultralytics YOLOv8 export",
        "author": "girth",
        "stride": "32",
        "task": "pose" if pose else "detect",
        "batch": "1",
        "imgsz": "[640, 640]",
        "names": "{0: 'object'}" if pose else "{0: 'red', 1: 'green'}",
    }
    if pose:
        meta["kpt_shape"] = "[4, 3]"
    save(g, f"{name}.onnx", meta)


yolo("yolov8_pose", pose=True)
yolo("yolov8_det", pose=False)


# An Ultralytics export with its own NMS (nms=True): output0 [1, 300, 6 + 51], not the raw
# [1, 56, N]; girth must refuse it by name rather than misread it.
g = h.make_graph(
    [h.make_node("ReduceMean", ["images"], ["m"], keepdims=0),
     h.make_node("Expand", ["m", "nms_shape"], ["output0"])],
    "yolov8_pose_nms", [vi("images", [1, 3, 640, 640])], [vi("output0", [1, 300, 57])],
    [const("nms_shape", [1, 300, 57], np.int64)])
save(g, "bad_yolo_nms.onnx", {"task": "pose", "kpt_shape": "[17, 3]", "names": "{0: 'person'}",
                              "imgsz": "[640, 640]"})
