# Generator encoder: torchvision densenet121 (weights: pretrained=true or weights_path=FILE).
name: densenet121
