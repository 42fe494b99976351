"""FFDNet-style grayscale denoiser (Zhang, Zuo, Zhang 2018), sized for 2 CPU cores.

The image and a full-resolution noise-level map are stacked, pixel-unshuffled x2 into 8 half-size
channels, passed through conv-BN-ReLU layers, and pixel-shuffled back into a residual (the noise)
that is subtracted from the input. Pixel (un)shuffle is written as fixed one-hot (transposed)
convolutions with stride 2: OpenCV 4.6's ONNX importer runs Conv/ConvTranspose everywhere, while
its DepthToSpace/SpaceToDepth support is missing or version-dependent.
"""
import torch
import torch.nn as nn


def _unshuffle_weight(channels):
    # out channel c*4 + (dy*2 + dx) takes in channel c at offset (dy, dx), as nn.PixelUnshuffle.
    w = torch.zeros(channels * 4, channels, 2, 2)
    for c in range(channels):
        for dy in range(2):
            for dx in range(2):
                w[c * 4 + dy * 2 + dx, c, dy, dx] = 1.0
    return w


class FFDNet(nn.Module):
    def __init__(self, depth=8, width=32, bn=True):
        super().__init__()
        self.depth, self.width = depth, width
        # Fixed (not trained) layers: [x, sigma] -> 8 half-size channels, and 4 channels -> 1.
        self.unshuffle = nn.Conv2d(2, 8, 2, stride=2, bias=False)
        self.shuffle = nn.ConvTranspose2d(4, 1, 2, stride=2, bias=False)
        with torch.no_grad():
            self.unshuffle.weight.copy_(_unshuffle_weight(2))
            self.shuffle.weight.copy_(_unshuffle_weight(1))
        self.unshuffle.weight.requires_grad_(False)
        self.shuffle.weight.requires_grad_(False)
        layers = [nn.Conv2d(8, width, 3, padding=1), nn.ReLU(inplace=True)]
        for _ in range(depth - 2):
            layers += [nn.Conv2d(width, width, 3, padding=1, bias=not bn)]
            if bn:
                layers += [nn.BatchNorm2d(width)]
            layers += [nn.ReLU(inplace=True)]
        layers += [nn.Conv2d(width, 4, 3, padding=1)]
        self.body = nn.Sequential(*layers)
        # Start at the identity (zero residual). From a random residual a stack this narrow (the
        # width 15 ms per frame allows) first learns to cancel its own output, and then sits at
        # the identity: measured, 6x32 trained from the default init stayed at the noisy input's
        # PSNR for σ < 15/255, and from zero it gains 6 dB in 400 iterations.
        nn.init.zeros_(self.body[-1].weight)
        nn.init.zeros_(self.body[-1].bias)

    def forward(self, x, sigma):
        r = self.shuffle(self.body(self.unshuffle(torch.cat([x, sigma], 1))))
        return x - r


def fold_bn(model):
    """The same network with each BatchNorm folded into the preceding conv (eval statistics)."""
    folded = FFDNet(model.depth, model.width, bn=False)
    src = list(model.body)
    dst = [m for m in folded.body if isinstance(m, nn.Conv2d)]
    convs = []
    i = 0
    while i < len(src):
        m = src[i]
        if isinstance(m, nn.Conv2d):
            bn = src[i + 1] if i + 1 < len(src) and isinstance(src[i + 1], nn.BatchNorm2d) else None
            convs.append((m, bn))
        i += 1
    assert len(convs) == len(dst)
    with torch.no_grad():
        for (conv, bn), out in zip(convs, dst):
            w = conv.weight.clone()
            b = conv.bias.clone() if conv.bias is not None else torch.zeros(w.shape[0])
            if bn is not None:
                scale = bn.weight / torch.sqrt(bn.running_var + bn.eps)
                w = w * scale[:, None, None, None]
                b = (b - bn.running_mean) * scale + bn.bias
            out.weight.copy_(w)
            out.bias.copy_(b)
    return folded.eval()


def from_onnx(path):
    """The network of an exported model (BN folded into the convs, so none), its depth and width
    read off the graph; weights matched to layers by the graph's order, not by name."""
    import onnx
    import onnx.numpy_helper
    graph = onnx.load(path).graph
    weights = {i.name: torch.from_numpy(onnx.numpy_helper.to_array(i).copy()) for i in graph.initializer}
    convs = [n for n in graph.node if n.op_type in ("Conv", "ConvTranspose")]
    depth = len(convs) - 2
    width = weights[convs[1].input[1]].shape[0]
    model = FFDNet(depth, width, bn=False).eval()
    targets = [model.unshuffle] + [m for m in model.body if isinstance(m, nn.Conv2d)] + [model.shuffle]
    assert len(targets) == len(convs)
    with torch.no_grad():
        for node, module in zip(convs, targets):
            module.weight.copy_(weights[node.input[1]])
            if len(node.input) > 2:
                module.bias.copy_(weights[node.input[2]])
    return model


def export_onnx(model, path, tile):
    """Static-shape export (OpenCV 4.6 loads only those): inputs 'image' and 'sigma', 1x1xTxT."""
    model = model.eval()
    x = torch.zeros(1, 1, tile, tile)
    s = torch.zeros(1, 1, tile, tile)
    torch.onnx.export(model, (x, s), path, input_names=["image", "sigma"], output_names=["denoised"],
                      opset_version=11, do_constant_folding=True)
    _inline_identities(path)


def _inline_identities(path):
    # The exporter shares equal initializers through Identity nodes, which OpenCV 4.6 cannot
    # parse: give each consumer its own copy of the initializer instead.
    import onnx
    model = onnx.load(path)
    inits = {i.name: i for i in model.graph.initializer}
    keep = []
    for node in model.graph.node:
        if node.op_type == "Identity" and node.input[0] in inits:
            copy = onnx.TensorProto()
            copy.CopyFrom(inits[node.input[0]])
            copy.name = node.output[0]
            model.graph.initializer.append(copy)
        else:
            keep.append(node)
    del model.graph.node[:]
    model.graph.node.extend(keep)
    onnx.checker.check_model(model)
    onnx.save(model, path)
