# Generator encoder: torchvision mobilenet_v2 (weights: pretrained=true or weights_path=FILE).
name: mobilenet_v2
