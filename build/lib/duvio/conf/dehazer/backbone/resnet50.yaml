# Generator encoder: torchvision resnet50 (weights: pretrained=true or weights_path=FILE).
name: resnet50
