# Generator encoder: torchvision vgg16 (weights: pretrained=true or weights_path=FILE).
name: vgg16
