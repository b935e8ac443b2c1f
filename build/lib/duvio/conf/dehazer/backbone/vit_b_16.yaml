# Generator encoder: torchvision vit_b_16 (weights: pretrained=true or weights_path=FILE).
name: vit_b_16
